"""The keypoint rule: which of a detector's keypoints the localizer is given.

A keypoint counts when its confidence reaches the backend's ``model_keypoint_threshold``; when
fewer than :data:`MIN_KEPT` reach it, the :data:`MIN_KEPT` most confident ones (of confidence
> 0) count instead. A faint person (far, blurred, dark) often has only two or three keypoints
over OpenPifpaf's 0.15 although the rest sit in the right places: on KITTI's real OpenPifpaf
detections, 9 % of the people keep 1-8 keypoints, and from so few no localizer can read a scale
(the shipped one answered about 20 m for people 22-57 m away). ``mtvideo process``, ``mtvideo
evaluate`` and the training apply this one rule (docs/model.md).
"""

from __future__ import annotations

import numpy as np

#: the fewest keypoints the rule keeps when a person has that many with confidence > 0; chosen on
#: KITTI train.json (6-8 tie within 0.03 m of mean |Δr|; docs/evaluation.md)
MIN_KEPT = 7


def kept_keypoints(
    confidence: np.ndarray, threshold: float, min_kept: int = MIN_KEPT
) -> np.ndarray:
    """Boolean mask (..., 17) of the keypoints the rule keeps, for confidences (..., 17)."""
    conf = np.nan_to_num(np.asarray(confidence, dtype=np.float64), nan=0.0)
    if min_kept <= 0:
        return conf >= threshold
    kth = -np.sort(-conf, axis=-1)[..., min_kept - 1 : min_kept]
    return (conf >= np.minimum(threshold, kth)) & (conf > 0)
