"""The detector model: noise scales with pixel size, missing keypoints, the border, swaps."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mtvideo.synth.detector_noise import NoiseModel, apply_detector

N, T = 4000, 1


def _run(h_px, model=None, uv=None, size=(4000, 4000), seed=0, facing=(1.0, 0.0)):
    rng = np.random.default_rng(seed)
    if uv is None:
        uv = np.full((N, T, 17, 2), 2000.0) + rng.uniform(-0.3, 0.3, (N, T, 17, 2)) * h_px
    kps, det = apply_detector(
        rng, uv, np.full((N, T, 17), 10.0), np.full((N, T), float(h_px)),
        np.tile(np.array(size), (N, 1)), np.broadcast_to(np.array(facing), (N, T, 2)), model,
    )  # fmt: skip
    return uv, kps, det


def test_position_noise_scales_with_person_size():
    clean = replace(
        NoiseModel(),
        swap_prob=0.0,
        swap_prob_back=0.0,
        outlier_prob=0.0,
        occluder_prob=0.0,
        noise_abs_px=0.0,
    )
    spread = {}
    for h in (50, 200):
        uv, kps, _ = _run(h, clean)
        ok = kps[..., 2] > 0
        res = (kps[..., :2] - uv)[ok]
        spread[h] = np.std(res)
    assert 3.2 < spread[200] / spread[50] < 4.8


def test_small_people_lose_keypoints_and_detections():
    _, big, det_big = _run(250)
    _, small, det_small = _run(22)
    assert (small[..., 2] == 0).mean() > (big[..., 2] == 0).mean() + 0.2
    assert det_small.mean() < det_big.mean()
    assert (big[..., 2][det_big] > 0).mean() > 0.8


def test_missing_keypoints_are_zero_and_the_border_cuts():
    uv = np.zeros((N, T, 17, 2))
    uv[..., 0] = np.linspace(-200, 600, 17)  # half of the keypoints left of the image
    uv[..., 1] = 100
    _, kps, _ = _run(150, uv=uv, size=(640, 480))
    outside = uv[..., 0] < -50
    assert (kps[..., 2][outside] == 0).all()
    missing = kps[..., 2] == 0
    assert (kps[..., :2][missing] == 0).all()
    assert (kps[..., 0][~missing] >= -0.12 * 150 - 5).all()  # a little beyond the border at most


def test_left_right_swaps_and_face_from_behind():
    always = replace(NoiseModel(), swap_prob=1.0, occluder_prob=0.0)
    uv, kps, det = _run(300, always)
    both = (kps[:, :, 5, 2] > 0) & (kps[:, :, 6, 2] > 0) & det
    d_swapped = np.abs(kps[:, :, 5, :2] - uv[:, :, 6]).sum(-1)
    d_same = np.abs(kps[:, :, 5, :2] - uv[:, :, 5]).sum(-1)
    assert ((d_swapped < d_same)[both]).mean() > 0.4  # all pairs or arms swapped: shoulders move
    _, front, _ = _run(300, facing=(1.0, 0.0))
    _, back, _ = _run(300, facing=(-1.0, 0.0))
    assert front[..., 0, 2].mean() > 1.3 * back[..., 0, 2].mean()  # nose less sure from behind
