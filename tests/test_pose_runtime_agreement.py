"""The compiled networks find the people PyTorch finds, on real frames of the example clip.

Every runtime runs the installed YOLO11n-pose weights at the default inference size (1280, so
1280×960 for these 768×576 frames). The compiled models are the ones a user's run caches beside
the installed weights, exported once for all the tests here.
"""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.pose.yolo_backend import YoloPoseEstimator
from mtvideo.video import open_video

pytestmark = pytest.mark.slow

#: frames spread over the example clip (150 frames)
FRAMES = (0, 25, 50, 75, 100, 125, 149)


def box_iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


@pytest.fixture(scope="module")
def frames(example_clip) -> list[np.ndarray]:
    with open_video(example_clip) as reader:
        return [f.image for f in reader if f.index in FRAMES]


@pytest.fixture(scope="module")
def torch_people(frames):
    estimator = YoloPoseEstimator(device="cpu", runtime="torch")
    return [estimator(frame) for frame in frames]


def matched(reference, people):
    """Pairs (reference person, best-overlapping person of ``people`` or None, IoU)."""
    pairs = []
    for ref in reference:
        ious = [box_iou(ref.bbox, p.bbox) for p in people]
        best = int(np.argmax(ious)) if ious else -1
        pairs.append((ref, people[best] if ious else None, ious[best] if ious else 0.0))
    return pairs


@pytest.mark.parametrize("runtime", ["openvino", "onnxruntime"])
def test_compiled_network_agrees_with_pytorch(runtime, frames, torch_people):
    estimator = YoloPoseEstimator(device="cpu", runtime=runtime)
    found = [estimator(frame) for frame in frames]
    info = estimator.describe()
    assert info["runtime"] == runtime, info
    assert info["compiled_models"][0]["input_hw"] == [960, 1280]

    pairs = [
        pair for ref, got in zip(torch_people, found, strict=True) for pair in matched(ref, got)
    ]
    assert len(pairs) >= 20  # the frames hold enough people for the percentage to mean something
    assert sum(len(f) for f in found) == len(pairs)  # no extra people either
    good = [(ref, got) for ref, got, iou in pairs if iou >= 0.95]
    assert len(good) >= 0.99 * len(pairs)
    differences = [
        np.linalg.norm(ref.keypoints[:, :2] - got.keypoints[:, :2], axis=1).mean()
        for ref, got in good
    ]
    assert float(np.mean(differences)) <= 1.0
    scores = np.array([ref.score - got.score for ref, got in good])
    assert np.abs(scores).max() <= 0.01
