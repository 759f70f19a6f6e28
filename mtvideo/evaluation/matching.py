"""One-to-one matching of the tool's boxes to ground-truth boxes in each frame."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

#: the IoU a tool box needs with a ground-truth box to count as that person
MATCH_IOU = 0.3


def iou_xyxy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) IoU of boxes a (n, 4) and b (m, 4), both x1, y1, x2, y2."""
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 2], b[None, :, 2])
    y2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def match_frames(
    tool_frames: np.ndarray,
    tool_boxes: np.ndarray,
    gt_frames: np.ndarray,
    gt_boxes: np.ndarray,
    min_iou: float = MATCH_IOU,
) -> np.ndarray:
    """For every tool row, the index of its ground-truth row (−1 if unmatched).

    Hungarian assignment on IoU within each frame; pairs under ``min_iou`` are dropped.
    Frames are given in one numbering (the caller maps clip frames to GT frames).
    """
    out = np.full(len(tool_frames), -1, np.int64)
    for f in np.intersect1d(tool_frames, gt_frames):
        ti = np.flatnonzero(tool_frames == f)
        gi = np.flatnonzero(gt_frames == f)
        iou = iou_xyxy(tool_boxes[ti], gt_boxes[gi])
        rows, cols = linear_sum_assignment(-iou)
        keep = iou[rows, cols] >= min_iou
        out[ti[rows[keep]]] = gi[cols[keep]]
    return out
