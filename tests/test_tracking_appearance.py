"""Appearance: the keypoint-anchored colour descriptor, TorchScript ReID, and a crossing where
two people meet and turn back (motion alone swaps them; their clothes do not)."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from mtvideo.errors import InputError
from mtvideo.tracking import ColourDescriptor, DeepOCSort, TorchScriptReID, TrackerConfig

H, W = 240, 320
RED, BLUE, GREY, BLACK = (200, 40, 40), (40, 60, 200), (150, 150, 150), (30, 30, 30)


def person(cx: float, foot: float, h: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """A standing figure's box and keypoints (shoulders, hips, knees, ankles used)."""
    kps = np.zeros((17, 3))
    kps[:, 2] = 0.9
    heights = (0.93, 0.95, 0.95, 0.94, 0.94, 0.8, 0.8, 0.62, 0.62, 0.47, 0.47,
               0.52, 0.52, 0.28, 0.28, 0.03, 0.03)  # fmt: skip
    for i, f in enumerate(heights):
        side = -1 if i in (1, 3, 5, 7, 9, 11, 13, 15) else (1 if i > 0 else 0)
        kps[i, :2] = (cx + side * 0.12 * h, foot - f * h)
    box = np.array([cx - 0.22 * h, foot - h, cx + 0.22 * h, foot])
    return box, kps


def render(img: np.ndarray, kps: np.ndarray, shirt, trousers, h: float = 100.0) -> None:
    t = int(0.08 * h)
    for a, b in ((11, 15), (12, 16)):
        p, q = kps[a, :2].astype(int), kps[b, :2].astype(int)
        cv2.line(img, tuple(map(int, p)), tuple(map(int, q)), trousers, t)
    cv2.fillConvexPoly(img, kps[[5, 6, 12, 11], :2].astype(np.int32), shirt)
    for a, b in ((5, 9), (6, 10)):
        p, q = kps[a, :2].astype(int), kps[b, :2].astype(int)
        cv2.line(img, tuple(map(int, p)), tuple(map(int, q)), shirt, t)


def frame_with(people) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    img = (rng.random((H, W, 3)) * 40 + 100).astype(np.uint8)
    boxes, kps = [], []
    for cx, foot, shirt, trousers in people:
        box, k = person(cx, foot)
        render(img, k, shirt, trousers)
        boxes.append(box)
        kps.append(k)
    return img, np.array(boxes), np.array(kps)


def test_descriptor_is_unit_norm_and_bhattacharyya():
    img, boxes, kps = frame_with([(80, 200, RED, BLACK), (230, 200, BLUE, GREY)])
    desc = ColourDescriptor()(img, boxes, kps)
    np.testing.assert_allclose(np.linalg.norm(desc, axis=1), 1.0, rtol=1e-9)
    assert desc.min() >= 0
    img2, boxes2, kps2 = frame_with([(90, 205, RED, BLACK), (240, 195, BLUE, GREY)])
    desc2 = ColourDescriptor()(img2, boxes2, kps2)
    sim = desc2 @ desc.T  # dot products of sqrt histograms: Bhattacharyya coefficients
    assert sim[0, 0] > 0.9 and sim[1, 1] > 0.9
    assert sim[0, 1] < 0.6 and sim[1, 0] < 0.6


def test_descriptor_without_keypoints_and_empty_and_outside():
    img, boxes, _ = frame_with([(80, 200, RED, BLACK)])
    d = ColourDescriptor()(img, boxes, None)
    assert d.shape[0] == 1 and np.linalg.norm(d[0]) == pytest.approx(1.0)
    assert ColourDescriptor()(img, np.zeros((0, 4)), None).shape[0] == 0
    outside = ColourDescriptor()(img, np.array([[-100.0, -100, -50, -10]]), None)
    assert np.all(outside == 0)


def test_low_confidence_keypoints_do_not_anchor_regions():
    img, boxes, kps = frame_with([(80, 200, RED, BLACK)])
    hidden = kps.copy()
    hidden[0, 11:, 2] = 0.05  # legs not seen
    full = ColourDescriptor()(img, boxes, kps)[0]
    upper = ColourDescriptor()(img, boxes, hidden)[0]
    dim = full.size // 4
    assert np.all(upper[2 * dim :] == 0) and np.any(full[2 * dim :] > 0)


def meet_and_turn_back(config: TrackerConfig) -> set[tuple[int, int]]:
    """Two people walk towards each other, overlap (the far one undetected), turn back.

    Returns the set of (id of the left person, id of the right person) over the frames
    where both are output."""
    tracker = DeepOCSort(config, fps=10.0)
    pairs = set()
    for t in range(50):
        offset = 4.0 * (t if t <= 25 else 50 - t)  # side by side at t = 25
        xa, xb = 60 + offset, 260 - offset
        # draw the far one (a) first: b occludes it while they overlap
        img, boxes, kps = frame_with([(xa, 200, RED, BLACK), (xb, 206, BLUE, GREY)])
        visible = [0, 1] if abs(xa - xb) > 30 else [1]
        out = tracker.update(boxes[visible], np.full(len(visible), 0.9), img, kps[visible])
        if len(out) == 2:
            left = out.ids[np.argmin(out.boxes[:, 0])]
            right = out.ids[np.argmax(out.boxes[:, 0])]
            pairs.add((int(left), int(right)))
    return pairs


def test_appearance_fixes_a_meet_and_turn_back_swap():
    motion_only = meet_and_turn_back(TrackerConfig(appearance=False, cmc=False))
    with_colour = meet_and_turn_back(TrackerConfig(appearance=True, cmc=False))
    assert len(motion_only) > 1  # motion alone swaps the identities
    assert len(with_colour) == 1


def test_torchscript_reid_by_path(tmp_path):
    import torch

    class Tiny(torch.nn.Module):
        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.nn.functional.adaptive_avg_pool2d(x, 2).flatten(1)

    path = tmp_path / "reid.pt"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        torch.jit.script(Tiny()).save(str(path))
    img, boxes, _ = frame_with([(80, 200, RED, BLACK), (230, 200, BLUE, GREY)])
    feats = TorchScriptReID(path)(img, boxes)
    assert feats.shape == (2, 12)
    np.testing.assert_allclose(np.linalg.norm(feats, axis=1), 1.0, rtol=1e-6)
    tracker = DeepOCSort(TrackerConfig(reid_model=str(path), cmc=False))
    assert len(tracker.update(boxes, np.array([0.9, 0.9]), img)) == 2


def test_reid_bad_paths(tmp_path):
    with pytest.raises(InputError, match="not found"):
        TorchScriptReID(tmp_path / "missing.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(InputError, match="TorchScript"):
        TorchScriptReID(bad)


def test_descriptor_layout_is_the_same_with_and_without_keypoints():
    img, boxes, kps = frame_with([(80, 200, RED, BLACK)])
    with_kps = ColourDescriptor()(img, boxes, kps)
    without = ColourDescriptor()(img, boxes, None)
    assert with_kps.shape == without.shape
    assert (with_kps @ without.T)[0, 0] > 0.3  # the torso slots compare like with like
    tracker = DeepOCSort(TrackerConfig(cmc=False))
    for k in range(6):  # keypoints in some frames only: no shape clash
        tracker.update(boxes + k, np.array([0.9]), img, kps if k % 2 else None)
