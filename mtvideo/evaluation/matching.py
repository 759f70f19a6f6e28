"""One-to-one matching of the tool's boxes to ground-truth boxes in each frame."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from mtvideo.tracking.boxes import iou_matrix

#: the IoU a tool box needs with a ground-truth box to count as that person
MATCH_IOU = 0.3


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
        iou = iou_matrix(tool_boxes[ti], gt_boxes[gi])
        rows, cols = linear_sum_assignment(-iou)
        keep = iou[rows, cols] >= min_iou
        out[ti[rows[keep]]] = gi[cols[keep]]
    return out
