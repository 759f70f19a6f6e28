"""Camera-motion compensation on a synthetic video whose camera shakes by 30 px a frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from mtvideo.tracking import DeepOCSort, TrackerConfig
from mtvideo.tracking.cmc import SparseFlowCMC

H, W, N = 240, 320, 24


@pytest.fixture(scope="module")
def texture():
    rng = np.random.default_rng(0)
    noise = (rng.random((H + 200, W + 200, 3)) * 255).astype(np.uint8)
    return cv2.GaussianBlur(noise, (5, 5), 0)


def camera_offsets(shake: bool) -> np.ndarray:
    if not shake:
        return np.zeros((N, 2))
    rng = np.random.default_rng(1)
    return np.clip(np.cumsum(rng.choice([-30.0, 30.0], size=(N, 2)), axis=0), -90, 90)


def render(texture, k, offset):
    """Frame k and its two people's boxes, the camera shifted by ``offset`` (x, y)."""
    ox, oy = int(offset[0]), int(offset[1])
    img = texture[100 + oy : 100 + oy + H, 100 + ox : 100 + ox + W].copy()
    people = [np.array([60.0, 80, 90, 160]) + k * np.array([2.0, 0, 2, 0]),
              np.array([200.0, 70, 232, 155]) + k * np.array([-1.5, 0.5, -1.5, 0.5])]  # fmt: skip
    boxes = []
    for box, colour in zip(people, [(220, 30, 30), (30, 30, 220)], strict=True):
        b = box - np.array([ox, oy, ox, oy])
        cv2.rectangle(img, (int(b[0]), int(b[1])), (int(b[2]), int(b[3])), colour, -1)
        boxes.append(b)
    return img, np.array(boxes)


def id_sequence(texture, shake: bool, cmc: bool) -> list[tuple[int, ...]]:
    tracker = DeepOCSort(TrackerConfig(cmc=cmc, appearance=False, cmc_downscale=1.0))
    offsets = camera_offsets(shake)
    out = []
    for k in range(N):
        img, boxes = render(texture, k, offsets[k])
        out.append(tuple(tracker.update(boxes, np.array([0.9, 0.9]), img).ids.tolist()))
    return out


def test_translated_video_keeps_the_ids(texture):
    static = id_sequence(texture, shake=False, cmc=False)
    assert set(static) == {(1, 2)}
    assert id_sequence(texture, shake=True, cmc=True) == static
    # without compensation the same video breaks the identities (the test is not vacuous)
    assert id_sequence(texture, shake=True, cmc=False) != static


def test_estimates_the_translation(texture):
    cmc = SparseFlowCMC(downscale=2.0)
    a, boxes = render(texture, 0, (0, 0))
    b, _ = render(texture, 0, (12, -8))
    assert np.allclose(cmc.estimate(a, boxes), np.eye(2, 3))  # first frame: identity
    affine = cmc.estimate(b, boxes)
    np.testing.assert_allclose(affine[:, :2], np.eye(2), atol=0.02)
    np.testing.assert_allclose(affine[:, 2], [-12, 8], atol=1.0)  # content moves opposite


def test_identity_without_texture():
    cmc = SparseFlowCMC()
    flat = np.full((120, 160, 3), 90, np.uint8)
    for _ in range(3):
        np.testing.assert_array_equal(cmc.estimate(flat, np.zeros((0, 4))), np.eye(2, 3))


def test_cmc_off_without_frames():
    tracker = DeepOCSort(TrackerConfig(cmc=True))
    out = tracker.update(np.array([[0.0, 0, 10, 30]]), np.array([0.9]))
    assert len(out) == 1
