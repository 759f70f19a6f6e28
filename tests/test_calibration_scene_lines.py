"""The scene-lines cue of the self-calibration: vertical edges and long straight edges, on
simulated cameras with known truth (mtvideo.synth.scene_lines) and on drawn images."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mtvideo.calibration import plumb_lines, self_calibrate, simple_pose_of
from mtvideo.calibration.geometry import focal_from_hfov
from mtvideo.calibration.plumb_lines import StraightEdges, chain_segments
from mtvideo.calibration.scene_lines import (
    background,
    detect_segments,
    select_vertical,
    vertical_offsets,
)
from mtvideo.synth.crowd import CrowdCamera, real_crowd
from mtvideo.synth.scene_lines import scene_segments

CAM = CrowdCamera(height_m=8.0, pitch_deg=20.0, roll_deg=3.0, hfov_deg=60.0, k1=-0.2, n_people=12)


def _simple(cam: CrowdCamera) -> tuple[float, float, float]:
    """(focal, pitch, roll) in the self-calibration's terms."""
    _, pitch, roll = simple_pose_of(cam.camera())
    return focal_from_hfov(cam.hfov_deg, cam.image_size[0]), math.radians(pitch), math.radians(roll)


def test_true_verticals_point_at_the_true_vanishing_point():
    """Plumb edges seen through a barrel lens: under the true camera and lens their pieces lie
    on the lines to the vanishing point (to rounding); a focal 10 % off, a pitch 1° off or the
    lens left out move them by tenths of a pixel or more."""
    rng = np.random.default_rng(0)
    seg = scene_segments(rng, CAM.camera(), 12, 0, 0, tilt_sd_deg=0.0, noise_px=0.0)
    assert len(seg) >= 12
    f, pitch, roll = _simple(CAM)
    size = CAM.image_size
    off, _ = vertical_offsets(seg, size, f, pitch, roll, CAM.k1)
    assert np.median(np.abs(off)) < 0.02
    for wrong in [(1.1 * f, pitch, roll, CAM.k1), (f, pitch + math.radians(1), roll, CAM.k1),
                  (f, pitch, roll, 0.0)]:  # fmt: skip
        assert np.median(np.abs(vertical_offsets(seg, size, *wrong)[0])) > 0.1


def test_clutter_is_not_taken_for_verticals():
    """Of vertical pieces among clutter in every direction and ground lines, the gate keeps the
    vertical ones and few others."""
    rng = np.random.default_rng(1)
    camera = CAM.camera()
    vertical = scene_segments(rng, camera, 10, 0, 0)
    clutter = scene_segments(rng, camera, 0, 8, 60)
    seg = np.r_[vertical, clutter]
    chosen = select_vertical(seg, CAM.image_size, *_simple(CAM), CAM.k1)
    assert chosen[: len(vertical)].mean() > 0.95
    assert chosen[len(vertical) :].mean() < 0.1


def test_pieces_of_a_long_edge_are_chained():
    """A 20 m kerb through the lens comes out as pieces; they form one chain, and a lone short
    segment forms none."""
    rng = np.random.default_rng(2)
    camera = CAM.camera()
    kerb = np.zeros((0, 4))
    while len(kerb) < 4:  # a kerb long enough to cross the view
        kerb = scene_segments(rng, camera, 0, 1, 0, noise_px=0.1)
    chains = chain_segments(np.r_[kerb, [[10.0, 10.0, 40.0, 60.0]]], CAM.image_size)
    assert len(chains) == 1
    assert len(chains[0]) >= 0.8 * len(kerb)


def test_detector_finds_drawn_edges_behind_passers_by():
    """The median of a few frames keeps a drawn doorway and loses a person who walks past it;
    the detector finds the doorway's two long vertical sides."""
    import cv2

    frames = []
    for k in range(7):
        img = np.full((360, 480), 90, np.uint8)
        cv2.rectangle(img, (180, 60), (300, 330), 200, -1)
        cv2.rectangle(img, (40 + 60 * k, 150), (80 + 60 * k, 330), 20, -1)  # a passer-by
        frames.append(img)
    seg = detect_segments(background(frames))
    u = (seg[:, 0] + seg[:, 2]) / 2
    dv = np.abs(seg[:, 3] - seg[:, 1])
    for side in (180, 300):
        assert np.any((np.abs(u - side) < 3) & (dv > 200)), seg


@pytest.fixture(scope="module")
def crowds(shared_data):
    """Simulated cameras of the issue's mix, each with a crowd of real walkers and a scene of
    vertical structures, ground lines and clutter."""
    eth = str(shared_data / "eth_ucy")
    cams = [
        CrowdCamera(6.0, 12.0, 2.0, 45.0, 0.0, 10),
        CrowdCamera(9.0, 22.0, -3.0, 70.0, -0.15, 12),
        CrowdCamera(4.5, 16.0, 1.0, 55.0, 0.0, 8),
        CrowdCamera(12.0, 30.0, 4.0, 40.0, -0.1, 10),
        CrowdCamera(7.0, 9.0, -1.0, 60.0, 0.0, 15),
        CrowdCamera(5.0, 25.0, 0.0, 80.0, -0.25, 10),
    ]
    out = []
    for k, cam in enumerate(cams):
        crowd = real_crowd(np.random.default_rng([5, k]), cam, eth)
        assert crowd is not None
        lines = scene_segments(np.random.default_rng([6, k]), crowd.camera, 12, 6, 30)
        out.append((cam, crowd, lines))
    return out


def _fov_errors(crowds, with_lines: bool) -> list[float]:
    errs = []
    for cam, crowd, lines in crowds:
        res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0,
                             lines=lines if with_lines else None)  # fmt: skip
        fov = (res.estimate or {}).get("hfov_deg")
        errs.append(math.inf if fov is None else abs(fov / cam.hfov_deg - 1))
    return errs


def test_vertical_edges_sharpen_the_focal_length(crowds, monkeypatch):
    """On these cameras the people alone leave the field of view a few per cent off; the
    scene's vertical edges cut the median error by at least a third."""
    monkeypatch.setattr(plumb_lines, "USE_STRAIGHT", False)
    alone, with_lines = _fov_errors(crowds, False), _fov_errors(crowds, True)
    assert np.median(with_lines) < 0.67 * np.median(alone), (alone, with_lines)


def test_check_image_shows_the_vertical_edges():
    """The check image draws the edges the fit used, in orange, and names them in its legend."""
    from mtvideo.calibration.check_image import _EDGE, draw_check_image

    image = np.full((360, 480, 3), 60, np.uint8)
    edge = np.array([[100.0, 40.0, 104.0, 300.0]])
    out = draw_check_image(image, CAM.camera(), lines=edge)
    column = out[60:280, 96:110]
    assert (np.abs(column.astype(int) - np.array(_EDGE)).sum(-1) < 30).sum() > 100
    plain = draw_check_image(image, CAM.camera())
    assert (np.abs(plain[60:280, 96:110].astype(int) - np.array(_EDGE)).sum(-1) < 30).sum() == 0


def test_plumb_lines_read_the_lens():
    """Long ground lines through a barrel lens, chained from their pieces: straight again only
    when the true lens is undone (the ablation ``--scene-lines all`` of the benchmark)."""
    from types import SimpleNamespace

    cam = CrowdCamera(6.0, 18.0, -4.0, 75.0, -0.2, 10)
    seg = scene_segments(np.random.default_rng(9), cam.camera(), 0, 10, 30, noise_px=0.0)
    chains = chain_segments(seg, cam.image_size)
    assert len(chains) >= 2
    prob = SimpleNamespace(n_lens=1, _lens_col=1, image_size=cam.image_size, k1=lambda x: x[1])
    block = StraightEdges(seg, chains, prob)
    f = focal_from_hfov(cam.hfov_deg, cam.image_size[0])

    def cost(k1: float) -> float:
        r = block.residuals(prob, np.array([math.log(f), k1]))
        return float(r @ r)

    assert cost(cam.k1) < 1e-6
    assert cost(cam.k1 + 0.1) > 1.0 and cost(0.0) > cost(cam.k1 + 0.1)


def test_a_pinhole_fit_with_scene_lines_has_its_bootstrap(crowds, monkeypatch):
    """Without the lens (the ``--no-lens`` ablation) the edges' own bootstrap units still get a
    lens column: the fit reports its spreads instead of failing."""
    from mtvideo.calibration import people

    monkeypatch.setattr(people, "FIT_LENS", False)
    _, crowd, lines = crowds[1]
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=20, lines=lines)
    assert res.extra["scene_lines"]["vertical"] > 0
    assert res.spread["hfov_deg"] > 0 and res.estimate["k1"] == 0.0


def test_vertical_edges_batched_jacobian_matches_central_differences():
    """The vertical edges' Jacobian, its perturbed cameras evaluated in one batch, is the
    central difference of the block's own residuals column by column, the lens's included, and
    zero elsewhere."""
    from types import SimpleNamespace

    from mtvideo.calibration.scene_lines import VerticalLines, central_differences

    seg = scene_segments(np.random.default_rng(3), CAM.camera(), 15, 0, 0)
    f, pitch, roll = _simple(CAM)
    x = np.array([math.log(1.05 * f), pitch + 0.01, roll - 0.01, 0.0, 0.0, CAM.k1 + 0.03])
    prob = SimpleNamespace(x_start=x, image_size=CAM.image_size, k1_start=CAM.k1, n_lens=1,
                           _lens_col=5, k1=lambda z: float(z[5]))  # fmt: skip
    block = VerticalLines(seg, prob)
    assert block.n_units >= 8
    batched = block.jacobian(prob, x).toarray()
    plain = central_differences(lambda z: block.residuals(prob, z), x, [0, 1, 2, 5]).toarray()
    assert batched.shape == (block.n_units, len(x))
    np.testing.assert_allclose(batched, plain, rtol=1e-7, atol=1e-9)
    assert np.abs(batched[:, [0, 1, 2, 5]]).min(axis=0).max() > 0
    assert not batched[:, [3, 4]].any()
