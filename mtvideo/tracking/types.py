"""The tracking stage's output container."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Tracks:
    """The tracks output for one frame, as parallel arrays (M tracks).

    Attributes:
        ids: (M,) int64 track ids (≥ 1, given in order of first output).
        boxes: (M, 4) float64 boxes x1, y1, x2, y2 in pixels (the matched detections' boxes).
        scores: (M,) float64 scores of the matched detections.
        det_index: (M,) int64 index of each track's detection among this frame's inputs to
            ``update`` (before the score threshold), e.g. to attach keypoints.
    """

    ids: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    det_index: np.ndarray

    def __post_init__(self) -> None:
        ids = np.asarray(self.ids, dtype=np.int64).reshape(-1)
        m = len(ids)
        boxes = np.asarray(self.boxes, dtype=np.float64).reshape(-1, 4) if m else np.zeros((0, 4))
        scores = np.asarray(self.scores, dtype=np.float64).reshape(-1)
        det_index = np.asarray(self.det_index, dtype=np.int64).reshape(-1)
        if boxes.shape != (m, 4) or scores.shape != (m,) or det_index.shape != (m,):
            raise ValueError(
                "Tracks: ids (M,), boxes (M, 4), scores (M,), det_index (M,) must agree, got "
                f"{ids.shape}, {boxes.shape}, {scores.shape}, {det_index.shape}"
            )
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "scores", scores)
        object.__setattr__(self, "det_index", det_index)

    @classmethod
    def empty(cls) -> Tracks:
        return cls(np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64))

    def __len__(self) -> int:
        return len(self.ids)

    def __getitem__(self, index: np.ndarray | slice | list[int]) -> Tracks:
        """Rows selected by a boolean mask, indices or a slice (same type back)."""
        return Tracks(self.ids[index], self.boxes[index], self.scores[index], self.det_index[index])


@dataclass(frozen=True, eq=False)
class Poses:
    """One frame's detected people as the tracker takes them (N people).

    Attributes:
        boxes: (N, 4) float64 x1, y1, x2, y2 pixels (from the keypoints where they allow).
        scores: (N,) float64 detection scores.
        keypoints: (N, 17, 3) float64 x, y, confidence in pixels.
    """

    boxes: np.ndarray
    scores: np.ndarray
    keypoints: np.ndarray

    def __post_init__(self) -> None:
        scores = np.asarray(self.scores, dtype=np.float64).reshape(-1)
        n = len(scores)
        boxes = np.asarray(self.boxes, dtype=np.float64)
        keypoints = np.asarray(self.keypoints, dtype=np.float64)
        if n == 0:  # an empty frame may come as any empty arrays
            boxes = boxes.reshape(0, 4) if boxes.size == 0 else boxes
            keypoints = keypoints.reshape(0, 17, 3) if keypoints.size == 0 else keypoints
        if boxes.shape != (n, 4) or keypoints.shape != (n, 17, 3):
            raise ValueError(
                "Poses: boxes (N, 4), scores (N,), keypoints (N, 17, 3) must agree, got "
                f"{boxes.shape}, {scores.shape}, {keypoints.shape}"
            )
        object.__setattr__(self, "boxes", boxes)
        object.__setattr__(self, "scores", scores)
        object.__setattr__(self, "keypoints", keypoints)

    @classmethod
    def from_people(cls, people: list, padding=None) -> Poses:
        """Boxes from the keypoints by ``padding`` (a ``BoxPadding``; None: the default rule)."""
        from mtvideo.tracking.poses import BoxPadding, detections_from_people

        return cls(*detections_from_people(people, padding=padding or BoxPadding()))

    def __len__(self) -> int:
        return len(self.scores)
