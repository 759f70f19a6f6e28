"""The self-calibration does not hinge on noise far below the keypoints' own: its solver runs to
convergence, so a thousandth of a pixel moves the camera by a tiny fraction of its interval
(a capped solver stopped wherever it was and moved by a quarter of it)."""

from __future__ import annotations

import dataclasses

import numpy as np

from mtvideo.calibration import self_calibrate
from mtvideo.synth.simulated_crowd import simulated_crowd

KEYS = ("hfov_deg", "height_m", "pitch_deg")


def _jittered(frames, rng: np.random.Generator, sd_px: float):
    out = []
    for t, people in frames:
        moved = []
        for person in people:
            kps = np.array(person.keypoints, dtype=np.float64).reshape(17, 3)
            kps[:, :2] += rng.normal(0.0, sd_px, (17, 2))
            moved.append(dataclasses.replace(person, keypoints=kps))
        out.append((t, moved))
    return out


def test_a_thousandth_of_a_pixel_moves_the_camera_by_a_tiny_fraction_of_its_interval():
    crowd = simulated_crowd(np.random.default_rng(1), 7.0, 16.5, 3.0, 36.0, n_people=30)
    base = self_calibrate(crowd.frames, crowd.image_size, bootstrap=200)
    assert base.ok, base.reason
    for seed in (100, 101, 102):
        frames = _jittered(crowd.frames, np.random.default_rng(seed), 1e-3)
        res = self_calibrate(frames, crowd.image_size, bootstrap=200)
        assert res.ok, res.reason
        for key in KEYS:
            shift = abs(res.estimate[key] - base.estimate[key]) / base.spread[key]
            assert shift < 0.01, (seed, key, shift)


def test_the_fit_converges_on_real_walkers_behind_a_pinhole(shared_data):
    """Cameras 2, 11 and 13 of ``benchmarks/calibration.py --sim 100 --level 0 --seed 1`` (ETH/UCY
    walkers, pinholes): their lens sits at its pinhole bound, where a clipped step made every
    other step rejected and both passes ran into the evaluation limit; a step that fixes the
    lens at its bound converges."""
    from mtvideo.synth.crowd import draw_cameras, real_crowd

    cams = draw_cameras(np.random.default_rng(1), 100, (5, 40), False, 0.5)
    for index in (2, 11, 13):
        crowd = real_crowd(
            np.random.default_rng([1, index]), cams[index], str(shared_data / "eth_ucy")
        )
        res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
        assert res.extra["solver_converged"], (index, res.extra["solver_steps"])
