"""Association rules: OCM's sign, the quick path, the post-filter, adaptive weighting, DA."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.tracking.association import (
    adaptive_weights,
    associate_by_iou,
    associate_first,
    direction_score,
    filter_matches,
    unique_pairs,
)
from mtvideo.tracking.boxes import iou_matrix
from mtvideo.tracking.tracker import appearance_alpha


def test_aw_weights_official_example():
    s = np.array([[0.9, 0.3, 0.25], [0.2, 0.8, 0.7]])
    w = adaptive_weights(s, w_association_emb=0.75, max_diff=0.5)
    np.testing.assert_allclose(w, [[1.25, 1.25, 1.225], [1.05, 1.05, 1.025]])


def test_aw_needs_two_rows_or_columns():
    np.testing.assert_allclose(adaptive_weights(np.array([[0.9]]), 0.75, 0.5), [[0.75]])
    np.testing.assert_allclose(adaptive_weights(np.array([[0.9, 0.1]]), 0.75, 0.5), [[1.0, 1.0]])


@pytest.mark.parametrize(("score", "alpha"), [(0.6, 1.0), (1.0, 0.95), (0.8, 0.975)])
def test_dynamic_appearance_alpha(score, alpha):
    assert appearance_alpha(np.array([score]), 0.6, 0.95)[0] == pytest.approx(alpha)


def _ocm(det_box, velocity, score=1.0):
    previous = np.array([[100.0, 100.0, 120.0, 140.0]])
    return direction_score(
        np.asarray([det_box], float), np.array([score]), previous, np.array([True]),
        np.asarray([velocity], float), inertia=0.2,
    )[0, 0]  # fmt: skip


def test_ocm_sign():
    moving_right = (0.0, 1.0)  # (dy, dx)
    ahead = _ocm([130.0, 100.0, 150.0, 140.0], moving_right)
    behind = _ocm([70.0, 100.0, 90.0, 140.0], moving_right)
    across = _ocm([100.0, 130.0, 120.0, 170.0], moving_right)
    # inertia · score · 1/2 (arccos near ±1 amplifies the 1e-6 in the norm)
    assert ahead == pytest.approx(0.1, abs=1e-3)
    assert behind == pytest.approx(-0.1, abs=1e-3)
    assert across == pytest.approx(0.0, abs=1e-6)
    assert _ocm([130.0, 100.0, 150.0, 140.0], moving_right, 0.5) == pytest.approx(0.05, abs=1e-3)


def test_ocm_zero_without_previous_observation():
    out = direction_score(
        np.array([[130.0, 100.0, 150.0, 140.0]]), np.array([1.0]),
        np.zeros((1, 4)), np.array([False]), np.array([[0.0, 1.0]]), 0.2,
    )  # fmt: skip
    assert out[0, 0] == 0.0


def test_quick_path_takes_unique_pairs_even_against_the_costs():
    iou = np.array([[0.5, 0.2], [0.1, 0.35]])
    assert unique_pairs(iou, 0.3).tolist() == [[0, 0], [1, 1]]
    # a huge direction bonus for the crossed pairs is ignored on the quick path
    direction = np.array([[0.0, 5.0], [5.0, 0.0]])
    res = associate_first(iou, direction, None, 0.3, 0.75, False, 0.5)
    assert res.matches.tolist() == [[0, 0], [1, 1]]


def test_ambiguous_goes_to_hungarian_with_costs():
    iou = np.array([[0.5, 0.45], [0.45, 0.5]])
    assert unique_pairs(iou, 0.3) is None
    direction = np.array([[0.0, 0.2], [0.2, 0.0]])
    res = associate_first(iou, direction, None, 0.3, 0.75, False, 0.5)
    assert sorted(res.matches.tolist()) == [[0, 1], [1, 0]]


def test_appearance_decides_ambiguous_pairs():
    iou = np.array([[0.5, 0.48], [0.48, 0.5]])
    emb = np.array([[0.1, 0.9], [0.9, 0.1]])
    res = associate_first(iou, np.zeros((2, 2)), emb, 0.3, 0.75, True, 0.5)
    assert sorted(res.matches.tolist()) == [[0, 1], [1, 0]]


def test_post_filter_rejects_low_iou_pairs():
    iou = np.array([[0.29, 0.0], [0.0, 0.3]])
    res = filter_matches(np.array([[0, 0], [1, 1]]), iou, 0.3)
    assert res.matches.tolist() == [[1, 1]]  # IoU ≥ 0.3 kept, below rejected
    assert res.unmatched_dets.tolist() == [0]
    assert res.unmatched_tracks.tolist() == [0]


def test_post_filter_after_hungarian():
    # Hungarian pairs everything; the weak pair must come out unmatched
    iou = np.array([[0.6, 0.5], [0.05, 0.0]])
    res = associate_first(iou, np.zeros((2, 2)), None, 0.3, 0.75, False, 0.5)
    assert res.matches.tolist() == [[0, 0]]
    assert res.unmatched_dets.tolist() == [1]
    assert res.unmatched_tracks.tolist() == [1]


def test_ocr_round_threshold():
    assert len(associate_by_iou(np.array([[0.3]]), 0.3).matches) == 0  # strictly above
    assert associate_by_iou(np.array([[0.31]]), 0.3).matches.tolist() == [[0, 0]]


def test_empty_inputs():
    for shape in [(0, 3), (3, 0), (0, 0)]:
        res = associate_first(np.zeros(shape), np.zeros(shape), None, 0.3, 0.75, True, 0.5)
        assert len(res.matches) == 0
        assert len(res.unmatched_dets) == shape[0]
        assert len(res.unmatched_tracks) == shape[1]


def test_iou_negative_coordinates_and_degenerate():
    a = np.array([[-20.0, -30.0, 10.0, 0.0]])
    b = np.array([[-20.0, -30.0, 10.0, 0.0], [-5.0, -15.0, 25.0, 15.0], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(iou_matrix(a, b), [[1.0, 225 / (900 + 900 - 225), 0.0]])
