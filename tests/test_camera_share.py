"""``loc_sigma_m`` under a self-calibrated camera: the camera's share of b, scaled by
``CAMERA_SHARE_SCALE`` (fitted on the simulator, docs/provenance.md), is honest there, and
nothing else moves: not the positions, not the b of a camera without spread."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from mtvideo.pipeline.fusion import CAMERA_SHARE_SCALE, scale_camera_share

REPO = Path(__file__).resolve().parents[1]


def _feet_first_benchmark():
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import feet_first
    finally:
        sys.path.pop(0)
    return feet_first


def test_scale_camera_share_keeps_b_without_spread():
    b_noise = np.array([0.3, 1.0, 2.0])
    np.testing.assert_array_equal(scale_camera_share(b_noise, b_noise, 0.5), b_noise)
    b = np.array([0.5, 1.0, 2.5])  # camera shares 0.16, 0, 2.25 (in b²)
    np.testing.assert_allclose(
        scale_camera_share(b, b_noise, 0.5), np.sqrt(b_noise**2 + 0.25 * np.array([0.16, 0, 2.25]))
    )
    unplaced = scale_camera_share(np.array([np.nan, np.inf]), np.array([np.nan, np.inf]), 0.5)
    np.testing.assert_array_equal(unplaced, [np.nan, np.inf])


@pytest.fixture(scope="module")
def tuning_cameras(shared_data):
    """The first 12 cameras of the benchmark's tuning draw (``feet_first.py --seed 1``), drawn
    and self-calibrated as the benchmark does: (the benchmark module, the calibrated cases)."""
    from mtvideo.synth.crowd import draw_cameras

    ff = _feet_first_benchmark()
    eth_ucy = str(shared_data / "eth_ucy")
    cams = draw_cameras(np.random.default_rng(1), 12, (5, 40), False, 0.5)
    cases = [ff.calibrated_crowd((i, 1, cam, eth_ucy)) for i, cam in enumerate(cams)]
    return ff, [c for c in cases if c[-1] is not None]


def _feet_first(ff, crowd, truth, camera, share_scale=None):
    """Per frame: the true positions in ``camera``'s self frame, and feet first's positions,
    b and b without the camera's spread."""
    from mtvideo.calibration.geometry import to_self_frame

    axis = (float(camera.K[0, 2]), float(camera.K[1, 2]))
    frames = ff.placements(crowd, truth, camera, share_scale, policies=("feet first",))
    return [(to_self_frame(crowd.camera, xy, axis), *placed[0]) for xy, placed in frames]


@pytest.mark.slow
def test_self_calibrated_coverage_is_honest_on_the_tuning_cameras(tuning_cameras):
    """Feet first under the self-calibrated camera, the first 10 calibrated cameras of the
    tuning seed: half of the BEV errors within ln 2 · loc_sigma_m, to ± 0.1 (each camera's
    error is shared by its people, so a few cameras scatter: 0.503 here, 0.500 on all 108;
    the camera's share summed as before gave 0.625)."""
    ff, cases = tuning_cameras
    assert len(cases) == 10
    inside = [
        np.linalg.norm(xy - truth, axis=1) <= math.log(2.0) * b
        for _, _, crowd, found, _, camera in cases
        for truth, xy, b, _ in _feet_first(ff, crowd, found, camera)
    ]
    assert 0.4 <= np.mean(np.concatenate(inside)) <= 0.6


@pytest.mark.slow
def test_only_b_moves_and_a_camera_without_spread_keeps_it(tuning_cameras):
    """On one of those cameras, the shipped factor against 1.0: the same positions and the same
    b without the camera's spread (the predictor's), the camera's share of b² scaled by the
    factor squared; under the true camera (no spread, as a measured camera file) b is unchanged."""
    ff, cases = tuning_cameras
    _, _, crowd, found, _, camera = cases[0]
    for cam, share in ((camera, CAMERA_SHARE_SCALE**2), (crowd.camera, None)):
        shipped = _feet_first(ff, crowd, found, cam)
        whole = _feet_first(ff, crowd, found, cam, share_scale=1.0)
        for (_, xy, b, noise), (_, xy1, b1, noise1) in zip(shipped, whole, strict=True):
            np.testing.assert_array_equal(xy, xy1)
            np.testing.assert_array_equal(noise, noise1)
            if share is None:
                np.testing.assert_array_equal(b, b1)
            else:
                np.testing.assert_allclose(b**2 - noise**2, share * (b1**2 - noise1**2))
                assert (b1 > noise1).all()
