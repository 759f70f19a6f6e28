"""Detections for the tracker from pose estimates (the pose stage's :class:`Person`).

The box-from-keypoints rule. Keypoints lie inside the body: the highest are the eyes and ears,
below the top of the head, the lowest are the ankles, above the soles, and the widest are the
shoulders, hips or wrists, inside the clothes' outline. A keypoint box is therefore tighter than
a person detector's box, and IoU against tracks built from person boxes would be biased low. We
pad the tight box around the keypoints with confidence above ``min_conf`` by fractions of its
larger side ``L``: ``PAD_TOP·L`` above (head top), ``PAD_BOTTOM·L`` below (feet),
``PAD_SIDE·L`` left and right (arms, clothes). The fractions are the medians measured on the
example clip between YOLO11n-pose's own person boxes and its keypoints (606 people with at
least 12 keypoints above 0.5): 0.11, 0.12 and 0.06. The padded boxes then have a median IoU of
0.90 with the person boxes (0.60 unpadded). A person with fewer than two usable keypoints keeps
the pose stage's own box. The detection score is the pose score.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mtvideo.pose.types import Person, stack_people

PAD_TOP = 0.11
PAD_BOTTOM = 0.12
PAD_SIDE = 0.06


@dataclass(frozen=True)
class BoxPadding:
    """The padding rule above as one settings group (``TrackerSettings.box_padding``): fractions
    of the keypoints' larger extent added above, below and on each side."""

    top: float = PAD_TOP
    bottom: float = PAD_BOTTOM
    side: float = PAD_SIDE


#: the rule as calibrated, the default of every caller
DEFAULT_PADDING = BoxPadding()


def boxes_from_keypoints(
    keypoints: np.ndarray,
    fallback: np.ndarray | None = None,
    min_conf: float = 0.0,
    padding: BoxPadding = DEFAULT_PADDING,
) -> np.ndarray:
    """(N, 4) boxes x1, y1, x2, y2 from (N, 17, 3) keypoints by the padding rule above.

    Rows with fewer than two keypoints above ``min_conf`` take ``fallback[i]`` (or NaN).
    """
    kps = np.asarray(keypoints, dtype=np.float64).reshape(-1, 17, 3)
    out = np.full((len(kps), 4), np.nan)
    for i, k in enumerate(kps):
        visible = k[k[:, 2] > min_conf, :2]
        if len(visible) < 2:
            if fallback is not None:
                out[i] = np.asarray(fallback, dtype=np.float64)[i]
            continue
        x1, y1 = visible.min(axis=0)
        x2, y2 = visible.max(axis=0)
        side = max(x2 - x1, y2 - y1)
        out[i] = (
            x1 - padding.side * side,
            y1 - padding.top * side,
            x2 + padding.side * side,
            y2 + padding.bottom * side,
        )
    return out


def detections_from_people(
    people: Sequence[Person], min_conf: float = 0.0, padding: BoxPadding = DEFAULT_PADDING
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(boxes (N, 4), scores (N,), keypoints (N, 17, 3))`` for :meth:`DeepOCSort.update`."""
    keypoints, bboxes, scores = stack_people(list(people))
    boxes = boxes_from_keypoints(keypoints, fallback=bboxes, min_conf=min_conf, padding=padding)
    return boxes, scores.astype(np.float64), keypoints.astype(np.float64)
