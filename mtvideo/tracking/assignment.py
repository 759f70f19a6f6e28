"""The linear assignment problem for the tracker: the shortest augmenting path method.

The tracker solves a few small problems per frame (tens of detections against tens of tracks).
SciPy's ``linear_sum_assignment`` does the same in C, but importing ``scipy.optimize`` costs a
second of CPU on a slow core, which in ``mtvideo process`` competes for the GIL with the pose
network (``docs/pose.md``). This solver follows the same algorithm (Crouse 2016, "On implementing
2D rectangular assignment algorithms", the Jonker–Volgenant style shortest augmenting path with
dual variables), with the inner loop over columns in NumPy and the same tie-breaking, so it
returns the very pairs SciPy returns (``tests/test_assignment.py`` compares them on random,
tied and rectangular problems).
"""

from __future__ import annotations

import numpy as np


def linear_sum_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the assignment of least total ``cost`` (N, M), as SciPy returns them:
    ``min(N, M)`` pairs, sorted by row. Costs must be finite."""
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2:
        raise ValueError(f"cost must be a 2-D array, got shape {cost.shape}")
    if not np.isfinite(cost).all():
        raise ValueError("cost contains NaN or infinite entries")
    if cost.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy()
    transposed = cost.shape[0] > cost.shape[1]
    if transposed:
        cost = cost.T
    col4row = _solve(cost)
    rows = np.arange(cost.shape[0], dtype=np.int64)
    if not transposed:
        return rows, col4row
    order = np.argsort(col4row, kind="stable")
    return col4row[order], rows[order]


def _solve(cost: np.ndarray) -> np.ndarray:
    """The column of each row for a cost matrix with no more rows than columns."""
    n_rows, n_cols = cost.shape
    u = np.zeros(n_rows)
    v = np.zeros(n_cols)
    col4row = np.full(n_rows, -1, dtype=np.int64)
    row4col = np.full(n_cols, -1, dtype=np.int64)
    for cur_row in range(n_rows):
        shortest = np.full(n_cols, np.inf)
        path = np.full(n_cols, -1, dtype=np.int64)
        seen_rows = np.zeros(n_rows, dtype=bool)
        seen_cols = np.zeros(n_cols, dtype=bool)
        # the columns not yet reached, in the order the reference scan visits them
        remaining = np.arange(n_cols - 1, -1, -1, dtype=np.int64)
        min_val, i, sink = 0.0, cur_row, -1
        while sink == -1:
            seen_rows[i] = True
            reduced = min_val + cost[i, remaining] - u[i] - v[remaining]
            better = reduced < shortest[remaining]
            path[remaining[better]] = i
            shortest[remaining] = np.minimum(shortest[remaining], reduced)
            index = _lowest(shortest[remaining], row4col[remaining] == -1)
            min_val = float(shortest[remaining[index]])
            j = int(remaining[index])
            if row4col[j] == -1:
                sink = j
            else:
                i = int(row4col[j])
            seen_cols[j] = True
            # the reference removes the column by moving the last one into its place
            remaining[index] = remaining[-1]
            remaining = remaining[:-1]
        u[cur_row] += min_val
        others = seen_rows.copy()
        others[cur_row] = False
        u[others] += min_val - shortest[col4row[others]]
        v[seen_cols] -= min_val - shortest[seen_cols]
        j = sink
        while True:
            i = int(path[j])
            row4col[j] = i
            col4row[i], j = j, int(col4row[i])
            if i == cur_row:
                break
    return col4row


def _lowest(values: np.ndarray, free: np.ndarray) -> int:
    """The position the reference scan settles on: it takes each new minimum, and on a tie with
    the minimum so far a column no row holds yet. So: the last free column tied with the minimum
    after its first occurrence, or else that first occurrence."""
    low = values.min()
    at_min = np.flatnonzero(values == low)
    later_free = at_min[1:][free[at_min[1:]]]
    return int(later_free[-1]) if len(later_free) else int(at_min[0])
