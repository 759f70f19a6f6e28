"""Camera-motion compensation: a synthetic video whose camera shakes by 30 px a frame, and a real
frame of the example clip turned and zoomed by known similarities."""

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


# Rotation and scale: a real frame of the example clip, warped with a known similarity.

PEOPLE = np.array([[100.0, 150, 140, 250], [600, 300, 650, 420], [380, 60, 410, 130]])


@pytest.fixture(scope="module")
def real_frame(example_clip):
    from mtvideo.video import VideoReader

    with VideoReader(example_clip) as reader:
        return next(iter(reader)).image


def similarity(frame: np.ndarray, angle_deg: float, scale: float, shift=(0.0, 0.0)) -> np.ndarray:
    """The 2×3 map of a camera turning by ``angle_deg`` and zooming by ``scale`` about the
    frame's centre, then shifting: a pixel p of the first frame lands at ``M p``."""
    h, w = frame.shape[:2]
    m = cv2.getRotationMatrix2D((w / 2, h / 2), angle_deg, scale)
    m[:, 2] += shift
    return m


def warp_frame(frame: np.ndarray, m: np.ndarray) -> np.ndarray:
    return cv2.warpAffine(frame, m, (frame.shape[1], frame.shape[0]))


def warp_boxes(boxes: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Boxes moved with the content: centre through ``m``, sides scaled by its scale."""
    centre = np.stack([boxes[:, 0] + boxes[:, 2], boxes[:, 1] + boxes[:, 3]], axis=1) / 2
    half = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], axis=1) / 2
    half = half * np.sqrt(abs(np.linalg.det(m[:, :2])))
    centre = centre @ m[:, :2].T + m[:, 2]
    return np.concatenate([centre - half, centre + half], axis=1)


@pytest.mark.parametrize(
    ("angle", "scale", "shift"),
    [(3.0, 1.0, (0, 0)), (0.0, 1.05, (0, 0)), (-4.0, 0.95, (10, -6)), (8.0, 1.1, (0, 0))],
)
def test_estimates_rotation_and_scale(real_frame, angle, scale, shift):
    m = similarity(real_frame, angle, scale, shift)
    cmc = SparseFlowCMC(downscale=2.0)
    np.testing.assert_array_equal(cmc.estimate(real_frame, PEOPLE), np.eye(2, 3))
    affine = cmc.estimate(warp_frame(real_frame, m), warp_boxes(PEOPLE, m))
    # measured: 2×2 part within 0.0008, translation within 0.5 px at downscale 2
    np.testing.assert_allclose(affine[:, :2], m[:, :2], atol=0.003)
    np.testing.assert_allclose(affine[:, 2], m[:, 2], atol=1.5)
    got_angle = np.degrees(np.arctan2(affine[0, 1], affine[0, 0]))  # as cv2 counts it
    assert got_angle == pytest.approx(angle, abs=0.1)
    assert np.sqrt(np.linalg.det(affine[:, :2])) == pytest.approx(scale, abs=0.003)


@pytest.mark.parametrize("cmc", [True, False])
def test_predicted_boxes_follow_rotation_and_zoom(real_frame, cmc):
    """Three people stand still for 6 frames, then the camera turns 6° and zooms 8 % in a frame
    in which nobody is detected: the predictions alone must have moved with the scene."""
    tracker = DeepOCSort(TrackerConfig(appearance=False, cmc=cmc))
    for _ in range(6):
        tracker.update(PEOPLE, np.full(len(PEOPLE), 0.9), real_frame)
    m = similarity(real_frame, 6.0, 1.08)
    tracker.update(np.zeros((0, 4)), np.zeros(0), warp_frame(real_frame, m))
    predicted = np.array([trk.state_box() for trk in tracker.tracks])
    expected = warp_boxes(PEOPLE, m)
    if cmc:
        np.testing.assert_allclose(predicted, expected, atol=1.0)  # measured: within 0.3 px
    else:  # the test is not vacuous: without compensation they stay behind by 12–31 px
        assert np.abs(predicted - expected).max(axis=1).min() > 10.0


def test_rotating_zooming_video_keeps_the_ids(real_frame):
    rng = np.random.default_rng(3)
    maps = [similarity(real_frame, 0.0, 1.0)] + [
        similarity(real_frame, rng.choice([-5.0, 0.0, 5.0]), rng.choice([0.93, 1.0, 1.07]))
        for _ in range(19)
    ]

    def ids(cmc: bool) -> list[tuple[int, ...]]:
        tracker = DeepOCSort(TrackerConfig(appearance=False, cmc=cmc))
        scores = np.full(len(PEOPLE), 0.9)
        return [
            tuple(tracker.update(warp_boxes(PEOPLE, m), scores, warp_frame(real_frame, m)).ids)
            for m in maps
        ]

    assert set(ids(cmc=True)) == {(1, 2, 3)}
    assert len({i for frame in ids(cmc=False) for i in frame}) > 3  # identities break without
