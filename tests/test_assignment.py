"""The tracker's assignment solver returns the very pairs SciPy's returns (the tracker's regression
against the official OC-SORT code depends on it), on random, tied and rectangular problems."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment as scipy_lsa

from mtvideo.tracking.assignment import linear_sum_assignment


def problems():
    rng = np.random.default_rng(7)
    for _ in range(300):
        n, m = rng.integers(1, 25, size=2)
        kind = rng.integers(0, 4)
        if kind == 0:  # continuous costs
            yield rng.normal(size=(n, m))
        elif kind == 1:  # small integers: many ties
            yield rng.integers(0, 3, size=(n, m)).astype(float)
        elif kind == 2:  # a tracker's score matrix: mostly zero IoU, a few overlaps
            score = np.where(rng.random((n, m)) < 0.15, rng.random((n, m)), 0.0)
            yield -score
        else:  # all equal
            yield np.full((n, m), 0.5)


PROBLEMS = list(problems())


@pytest.mark.parametrize("cost", PROBLEMS, ids=[f"{c.shape[0]}x{c.shape[1]}" for c in PROBLEMS])
def test_same_pairs_as_scipy(cost):
    rows, cols = linear_sum_assignment(cost)
    ref_rows, ref_cols = scipy_lsa(cost)
    np.testing.assert_array_equal(rows, ref_rows)
    np.testing.assert_array_equal(cols, ref_cols)
    assert rows.dtype == np.int64 and cols.dtype == np.int64


def test_optimal_on_a_known_problem():
    cost = np.array([[4.0, 1.0, 3.0], [2.0, 0.0, 5.0], [3.0, 2.0, 2.0]])
    rows, cols = linear_sum_assignment(cost)
    assert rows.tolist() == [0, 1, 2] and cols.tolist() == [1, 0, 2]
    assert cost[rows, cols].sum() == 5.0


def test_rectangular_both_ways_and_empty():
    cost = np.array([[10.0, 1.0, 7.0, 3.0], [2.0, 9.0, 8.0, 4.0]])
    rows, cols = linear_sum_assignment(cost)
    assert rows.tolist() == [0, 1] and cols.tolist() == [1, 0]
    rows_t, cols_t = linear_sum_assignment(cost.T)
    assert rows_t.tolist() == [0, 1] and cols_t.tolist() == [1, 0]
    for shape in ((0, 0), (0, 3), (3, 0)):
        r, c = linear_sum_assignment(np.zeros(shape))
        assert r.size == 0 and c.size == 0


def test_rejects_bad_costs():
    with pytest.raises(ValueError, match="2-D"):
        linear_sum_assignment(np.zeros(3))
    with pytest.raises(ValueError, match="NaN or infinite"):
        linear_sum_assignment(np.array([[0.0, np.nan]]))


def test_tracker_association_same_pairs_with_or_without_scipy_loaded(monkeypatch):
    """The tracker takes SciPy's solver only when SciPy is loaded anyway; the pairs are the same."""
    import sys

    from mtvideo.tracking import association

    rng = np.random.default_rng(3)
    score = np.where(rng.random((9, 12)) < 0.3, rng.random((9, 12)), 0.0)
    with_scipy = association.linear_assignment(score)
    monkeypatch.delitem(sys.modules, "scipy.optimize")
    calls = []
    monkeypatch.setattr(
        association,
        "linear_sum_assignment",
        lambda cost: calls.append(cost.shape) or linear_sum_assignment(cost),
    )
    without = association.linear_assignment(score)
    assert calls == [(9, 12)]
    np.testing.assert_array_equal(with_scipy, without)
    assert len(without) == 9
