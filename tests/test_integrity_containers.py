"""Issue 26, part A, point 11: the containers check their shapes on creation, as
docs/architecture.md says. Before the fix 3 keypoint sets, 2 boxes and 1 score made a valid
``Poses``, and a ``Frame`` took any array."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.tracking.types import Poses
from mtvideo.video.frame import Frame


def test_poses_with_mismatched_arrays_are_refused():
    with pytest.raises(
        ValueError, match=r"Poses: .* must agree, got \(2, 4\), \(1,\), \(3, 17, 3\)"
    ):
        Poses(np.zeros((2, 4)), np.ones(1), np.zeros((3, 17, 3)))
    with pytest.raises(ValueError, match="must agree"):
        Poses(np.zeros((1, 4)), np.ones(1), np.zeros((1, 16, 3)))


def test_poses_that_agree_are_accepted_and_empty_ones_too():
    poses = Poses(np.zeros((2, 4)), [0.9, 0.8], np.zeros((2, 17, 3)))
    assert len(poses) == 2 and poses.scores.dtype == np.float64
    empty = Poses(np.zeros(0), np.zeros(0), np.zeros(0))
    assert empty.boxes.shape == (0, 4) and empty.keypoints.shape == (0, 17, 3)


def test_poses_from_real_people(short_poses):
    from mtvideo.pose.jsonio import read_poses

    frame = next(f for f in read_poses(short_poses) if f.people)
    poses = Poses.from_people(frame.people)
    assert poses.keypoints.shape == (len(frame.people), 17, 3)


@pytest.mark.parametrize(
    ("image", "needle"),
    [
        (np.zeros((4, 5), np.uint8), r"\(H, W, 3\) RGB, got \(4, 5\)"),
        (np.zeros((4, 5, 4), np.uint8), r"got \(4, 5, 4\)"),
        (np.zeros((4, 5, 3), np.float32), "uint8, got float32"),
        (np.zeros((0, 5, 3), np.uint8), "empty"),
        ([[1, 2, 3]], "got list"),
    ],
)
def test_frames_with_a_wrong_image_are_refused(image, needle):
    with pytest.raises(ValueError, match=needle):
        Frame(0, 0.0, image)


def test_frames_with_a_wrong_index_are_refused():
    with pytest.raises(ValueError, match="index must be >= 0"):
        Frame(-1, 0.0, np.zeros((4, 5, 3), np.uint8))


def test_decoded_frames_pass(example_clip):
    from mtvideo.video import VideoReader

    frame = next(iter(VideoReader(example_clip, end_s=0.2)))
    assert (frame.height, frame.width) == (576, 768)
