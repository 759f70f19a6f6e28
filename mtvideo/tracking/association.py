"""Association: the assignment solver, OCM's direction cost, adaptive weighting, OC-SORT's rules.

All matrices are laid out (detections, tracks). Matches are (K, 2) int arrays of
``(detection index, track index)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from mtvideo.tracking.boxes import directions

_NO_MATCH = np.zeros((0, 2), dtype=np.int64)


@dataclass(frozen=True)
class Assignment:
    """Result of one association round (indices into the round's inputs)."""

    matches: np.ndarray  # (K, 2) det, track
    unmatched_dets: np.ndarray  # (N - K,)
    unmatched_tracks: np.ndarray  # (M - K,)


def linear_assignment(score: np.ndarray) -> np.ndarray:
    """Pairs maximising the total ``score`` (N, M): SciPy's Hungarian solver on ``-score``, the
    solver the official tracker uses, so the regression against it can be exact."""
    if score.size == 0:
        return _NO_MATCH
    rows, cols = linear_sum_assignment(-score)
    return np.stack([rows, cols], axis=1).astype(np.int64)


def unique_pairs(iou: np.ndarray, threshold: float) -> np.ndarray | None:
    """OC-SORT's quick path: if every detection and every track has at most one IoU above
    ``threshold`` (strictly) and at least one pair does, those pairs are the matches."""
    above = iou > threshold
    if iou.size == 0 or not above.any():
        return None
    if above.sum(axis=1).max() == 1 and above.sum(axis=0).max() == 1:
        return np.argwhere(above).astype(np.int64)
    return None


def filter_matches(pairs: np.ndarray, iou: np.ndarray, threshold: float) -> Assignment:
    """Keep pairs with IoU ≥ ``threshold``; the rest become unmatched.

    Unmatched detections are listed as the official code lists them: first those never paired
    (ascending), then the rejected pairs' detections in pair order.
    """
    n_dets, n_trks = iou.shape
    pairs = pairs.reshape(-1, 2).astype(np.int64)
    never_d = np.setdiff1d(np.arange(n_dets), pairs[:, 0])
    never_t = np.setdiff1d(np.arange(n_trks), pairs[:, 1])
    ok = iou[pairs[:, 0], pairs[:, 1]] >= threshold if len(pairs) else np.zeros(0, bool)
    return Assignment(
        matches=pairs[ok],
        unmatched_dets=np.concatenate([never_d, pairs[~ok, 0]]).astype(np.int64),
        unmatched_tracks=np.concatenate([never_t, pairs[~ok, 1]]).astype(np.int64),
    )


def direction_score(
    det_boxes: np.ndarray,
    det_scores: np.ndarray,
    previous_boxes: np.ndarray,
    previous_valid: np.ndarray,
    velocities: np.ndarray,
    inertia: float,
) -> np.ndarray:
    """OCM's velocity-consistency term (N, M), added to IoU.

    For track j with unit velocity ``v_j`` (dy, dx) and the direction ``d_ij`` from its
    observation ``delta_t`` frames back to detection i, the term is
    ``inertia · score_i · (π/2 − arccos(v_j · d_ij)) / π``: +inertia·score/2 when the detection
    continues the motion, −inertia·score/2 when it reverses it, 0 for tracks without a
    velocity or without a previous observation.
    """
    dy, dx = directions(previous_boxes, det_boxes)  # (M, N)
    cos = velocities[:, 1:2] * dx + velocities[:, 0:1] * dy
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    term = (np.pi / 2.0 - np.abs(angle)) / np.pi
    term = term * previous_valid[:, None].astype(np.float64) * inertia
    return term.T * np.asarray(det_scores, dtype=np.float64)[:, None]


def adaptive_weights(emb_cost: np.ndarray, w_association_emb: float, max_diff: float) -> np.ndarray:
    """Deep OC-SORT's adaptive weighting (the official "difference" form).

    Each entry gets ``w_association_emb`` plus half of the (capped at ``max_diff``) gap between
    the best and second-best similarity of its row, plus the same for its column. A row or
    column needs at least two entries to get a bonus.
    """
    s = np.asarray(emb_cost, dtype=np.float64)
    w = np.full_like(s, w_association_emb)
    n, m = s.shape
    if m >= 2:
        top2 = -np.sort(-s, axis=1)[:, :2]
        w += (np.minimum(top2[:, 0] - top2[:, 1], max_diff) / 2.0)[:, None]
    if n >= 2:
        top2 = -np.sort(-s, axis=0)[:2, :]
        w += (np.minimum(top2[0] - top2[1], max_diff) / 2.0)[None, :]
    return w


def associate_first(
    iou: np.ndarray,
    direction: np.ndarray,
    emb_cost: np.ndarray | None,
    threshold: float,
    w_association_emb: float,
    adaptive: bool,
    aw_param: float,
) -> Assignment:
    """First round: quick path for unambiguous IoU pairs, otherwise Hungarian on
    IoU + OCM (+ weighted appearance); then the IoU post-filter."""
    if min(iou.shape) == 0:
        return filter_matches(_NO_MATCH, iou, threshold)
    pairs = unique_pairs(iou, threshold)
    if pairs is None:
        score = iou + direction
        if emb_cost is not None and emb_cost.size:
            if adaptive:
                weights = adaptive_weights(emb_cost, w_association_emb, aw_param)
            else:
                weights = w_association_emb
            score = score + emb_cost * weights
        pairs = linear_assignment(score)
    return filter_matches(pairs, iou, threshold)


def associate_by_iou(iou: np.ndarray, threshold: float) -> Assignment:
    """OCR's second round: Hungarian on IoU only if some IoU exceeds ``threshold``."""
    if min(iou.shape) == 0 or iou.max() <= threshold:
        return filter_matches(_NO_MATCH, iou, threshold)
    return filter_matches(linear_assignment(iou), iou, threshold)
