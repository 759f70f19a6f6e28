"""The pose stage's output container.

A :class:`Person` is one detected human in one frame: 17 COCO keypoints in the original frame's
pixels (OpenPifpaf's order), a box and a score. Backends convert their own result objects into
``Person`` at the edge; nothing downstream sees a backend's types.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class Keypoint(IntEnum):
    """The 17 COCO keypoints by name, valued by their index in a person's keypoint array: write
    ``kps[:, Keypoint.LEFT_ANKLE]``, never ``kps[:, 15]``."""

    NOSE = 0
    LEFT_EYE = 1
    RIGHT_EYE = 2
    LEFT_EAR = 3
    RIGHT_EAR = 4
    LEFT_SHOULDER = 5
    RIGHT_SHOULDER = 6
    LEFT_ELBOW = 7
    RIGHT_ELBOW = 8
    LEFT_WRIST = 9
    RIGHT_WRIST = 10
    LEFT_HIP = 11
    RIGHT_HIP = 12
    LEFT_KNEE = 13
    RIGHT_KNEE = 14
    LEFT_ANKLE = 15
    RIGHT_ANKLE = 16


#: the keypoints' names in array order (``"left_ankle"``, ...), as the tables' columns spell them
COCO_KEYPOINTS: tuple[str, ...] = tuple(k.name.lower() for k in Keypoint)
N_KEYPOINTS = len(COCO_KEYPOINTS)


@dataclass(frozen=True, eq=False)
class Person:
    """One person in one frame.

    Attributes:
        keypoints: (17, 3) float32, columns x, y (pixels of the original frame) and confidence in
            [0, 1]; a keypoint that was not found has confidence 0.
        bbox: (4,) float32 box x1, y1, x2, y2 in pixels.
        score: detection score in [0, 1].
    """

    keypoints: np.ndarray
    bbox: np.ndarray
    score: float

    def __post_init__(self) -> None:
        kps = np.asarray(self.keypoints, dtype=np.float32)
        if kps.shape != (N_KEYPOINTS, 3):
            raise ValueError(f"Person.keypoints must have shape (17, 3), got {kps.shape}")
        box = np.asarray(self.bbox, dtype=np.float32).reshape(-1)
        if box.shape != (4,):
            raise ValueError(f"Person.bbox must have 4 numbers (x1, y1, x2, y2), got {box.shape}")
        object.__setattr__(self, "keypoints", kps)
        object.__setattr__(self, "bbox", box)
        object.__setattr__(self, "score", float(self.score))


def stack_people(people: list[Person]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parallel arrays (keypoints (N, 17, 3), boxes (N, 4), scores (N,)) for a frame's people."""
    if not people:
        return (
            np.zeros((0, N_KEYPOINTS, 3), np.float32),
            np.zeros((0, 4), np.float32),
            np.zeros((0,), np.float32),
        )
    return (
        np.stack([p.keypoints for p in people]),
        np.stack([p.bbox for p in people]),
        np.asarray([p.score for p in people], np.float32),
    )
