"""The per-person table: one row per track, summarised from the per-frame trajectory table.

Analysts open this one first: when each person was seen, how far and how fast they walked, where
they entered and left, and how close they came (and were predicted to come) to the camera.

MT places a person anew in every frame, so the per-frame positions jitter by decimetres; summed
frame to frame at 7–30 fps that jitter would make a person standing still "walk" several metres.
The summary therefore works on smoothed positions, sampled at about ``step_s`` (0.5 s, MT's own
2 Hz step):

1. **Segments.** A track's rows with a finite position are split wherever two consecutive rows are
   more than ``max_gap_s`` (1 s) apart (the tracker lost the person for a while). Nothing is
   counted across such a gap: the jump from where the person was lost to where they were found
   again adds no path and no speed, because how they got there was not seen.
2. **Bins.** Each segment's time span is cut into a whole number of equal bins of about
   ``step_s`` (``round(span / step_s)`` bins, at least one); each bin becomes one node, at the
   mean time and mean position of its rows, each row weighted by ``1 / loc_sigma_m²`` (the
   localizer's own uncertainty), so a row MT itself doubts barely counts. Weighted means of whole
   bins are exact for straight walking, also at a segment's ends.
3. **Median of 3.** Each coordinate of the nodes is replaced by the median of itself and its two
   neighbours, which removes single outlying nodes and leaves straight walking unchanged; a
   segment's first and last nodes by the median of themselves, their neighbour and the line
   through the next two nodes (Tukey's end-point rule).

``path_length_m`` sums the distances between consecutive nodes of each segment; ``mean_speed_mps``
is that path over the time the nodes span; ``p95_speed_mps`` is the 95th percentile of the node to
node speeds (steps shorter than half a bin, which only happen beside a short hole in the rows, are
left out of the percentile). The entry and exit are the first and last nodes. ``distance_m`` is
smoothed the same way before its minimum is taken. The predicted closest approach is the smallest
``closest_pred_m`` of the track's rows, and ``min_closest_pred_s`` the time at which that approach
was predicted to happen: that row's ``time_s`` plus its ``closest_pred_s``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_path

#: (name, dtype) of the per-person columns, in order. ``Int64`` is pandas' integer with nulls.
PEOPLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("track_id", "int64"),
    ("first_frame", "int64"),
    ("last_frame", "int64"),
    ("first_s", "float64"),
    ("last_s", "float64"),
    ("duration_s", "float64"),
    ("rows", "int64"),
    ("path_length_m", "float64"),
    ("mean_speed_mps", "float64"),
    ("p95_speed_mps", "float64"),
    ("entry_x_m", "float64"),
    ("entry_y_m", "float64"),
    ("exit_x_m", "float64"),
    ("exit_y_m", "float64"),
    ("min_distance_m", "float64"),
    ("min_distance_s", "float64"),
    ("min_distance_frame", "Int64"),
    ("min_closest_pred_m", "float64"),
    ("min_closest_pred_s", "float64"),
    ("min_closest_pred_frame", "Int64"),
)

#: per-frame columns the summary reads (``loc_sigma_m`` may be missing: equal weights then)
INPUT_COLUMNS = (
    "frame",
    "time_s",
    "track_id",
    "bev_x_m",
    "bev_y_m",
    "distance_m",
    "loc_sigma_m",
    "closest_pred_m",
    "closest_pred_s",
)
OPTIONAL_COLUMNS = ("loc_sigma_m",)

STEP_S = 0.5
MAX_GAP_S = 1.0
#: floor of the localizer's sigma in the weights, so no single row dominates a bin
MIN_SIGMA_M = 0.05
#: decimals written to the CSV (the Parquet file keeps full precision)
CSV_DECIMALS = 3
TIME_DECIMALS = 4


def _segments(t: np.ndarray, max_gap_s: float) -> list[slice]:
    """Slices of ``t`` (sorted) between gaps longer than ``max_gap_s``."""
    cuts = np.flatnonzero(np.diff(t) > max_gap_s) + 1
    bounds = [0, *cuts.tolist(), len(t)]
    return [slice(a, b) for a, b in itertools.pairwise(bounds)]


def _median3(node_t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Centred running median of 3 along axis 0, with Tukey's end-point rule: an end node
    becomes the median of itself, its (smoothed) neighbour and the straight line through the
    next two smoothed nodes, extrapolated to its time. Straight walking stays exact."""
    if len(values) < 3:
        return values
    out = values.copy()
    out[1:-1] = np.median(np.stack([values[:-2], values[1:-1], values[2:]]), axis=0)
    for end, near, far in ((0, 1, 2), (-1, -2, -3)):
        slope = (out[near] - out[far]) / (node_t[near] - node_t[far])
        line = out[near] + slope * (node_t[end] - node_t[near])
        out[end] = np.median(np.stack([values[end], out[near], line]), axis=0)
    return out


def _nodes(
    t: np.ndarray, values: np.ndarray, weights: np.ndarray, step_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """One segment's smoothed nodes: weighted bin means over equal bins of about ``step_s``,
    then the median of 3.

    ``t`` is sorted, ``values`` is N×C and finite, ``weights`` positive. Returns (node times,
    node values C columns); a node's time is weighted like its values, so the node of a bin of
    straight walking lies on the walk whatever the weights.
    """
    span = float(t[-1] - t[0])
    bins = max(1, math.floor(span / step_s + 0.5))
    width = span / bins if span > 0 else 1.0
    index = np.minimum(((t - t[0]) / width).astype(np.int64), bins - 1)
    total = np.bincount(index, weights=weights, minlength=bins)
    keep = total > 0
    node_t = np.bincount(index, weights=weights * t, minlength=bins)[keep] / total[keep]
    node_v = (
        np.stack(
            [np.bincount(index, weights=weights * col, minlength=bins)[keep] for col in values.T],
            axis=1,
        )
        / total[keep, None]
    )
    return node_t, _median3(node_t, node_v)


def _row_weights(track: pd.DataFrame) -> np.ndarray:
    """Inverse-variance weights from the localizer's own uncertainty ``loc_sigma_m`` (floored
    at :data:`MIN_SIGMA_M`): a person half out of the frame, placed 10 m off with b = 6 m, counts
    a thousandth of a row with b = 0.2 m. Rows without a sigma get the track's median; a table
    without the column, equal weights."""
    if "loc_sigma_m" not in track.columns:
        return np.ones(len(track))
    sigma = track["loc_sigma_m"].to_numpy(np.float64)
    ok = np.isfinite(sigma) & (sigma > 0)
    if not ok.any():
        return np.ones(len(track))
    sigma = np.where(ok, sigma, np.median(sigma[ok]))
    return 1.0 / np.maximum(sigma, MIN_SIGMA_M) ** 2


#: one segment of a smoothed track: first and last row times, node times, node values
Segment = tuple[float, float, np.ndarray, np.ndarray]


def _smoothed(
    t: np.ndarray, values: np.ndarray, weights: np.ndarray, step_s: float, max_gap_s: float
) -> list[Segment]:
    """Per segment of the rows whose ``values`` are all finite: the times of its first and last
    rows, then its nodes (times, values)."""
    ok = np.isfinite(values).all(axis=1)
    t, values, weights = t[ok], values[ok], weights[ok]
    if len(t) == 0:
        return []
    return [
        (float(t[s][0]), float(t[s][-1]), *_nodes(t[s], values[s], weights[s], step_s))
        for s in _segments(t, max_gap_s)
    ]


def _motion(segments: list[Segment], step_s: float) -> dict[str, float]:
    """Path, speeds, entry and exit from the smoothed position nodes of one track."""
    out = dict.fromkeys(
        (
            "path_length_m",
            "mean_speed_mps",
            "p95_speed_mps",
            "entry_x_m",
            "entry_y_m",
            "exit_x_m",
            "exit_y_m",
        ),
        math.nan,
    )
    if not segments:
        return out
    steps_m, steps_s = [], []
    for *_, node_t, node_xy in segments:
        steps_m.append(np.hypot(*np.diff(node_xy, axis=0).T))
        steps_s.append(np.diff(node_t))
    dist, dt = np.concatenate(steps_m), np.concatenate(steps_s)
    out["path_length_m"] = float(dist.sum())
    if dt.sum() > 0:
        out["mean_speed_mps"] = float(dist.sum() / dt.sum())
        # a node step much shorter than a bin happens only beside a hole in the rows
        regular = dt >= 0.5 * step_s
        if regular.any():
            out["p95_speed_mps"] = float(np.percentile(dist[regular] / dt[regular], 95))
    out["entry_x_m"], out["entry_y_m"] = (float(v) for v in segments[0][3][0])
    out["exit_x_m"], out["exit_y_m"] = (float(v) for v in segments[-1][3][-1])
    return out


def _nearest_frame(track: pd.DataFrame, time_s: float) -> int:
    return int(track["frame"].iloc[int(np.argmin(np.abs(track["time_s"].to_numpy() - time_s)))])


def _one_person(track: pd.DataFrame, step_s: float, max_gap_s: float) -> dict[str, object]:
    t = track["time_s"].to_numpy(np.float64)
    row: dict[str, object] = {
        "track_id": int(track["track_id"].iloc[0]),
        "first_frame": int(track["frame"].iloc[0]),
        "last_frame": int(track["frame"].iloc[-1]),
        "first_s": float(t[0]),
        "last_s": float(t[-1]),
        "duration_s": float(t[-1] - t[0]),
        "rows": len(track),
    }
    weights = _row_weights(track)
    xy = track[["bev_x_m", "bev_y_m"]].to_numpy(np.float64)
    row.update(_motion(_smoothed(t, xy, weights, step_s, max_gap_s), step_s))

    row["min_distance_m"] = row["min_distance_s"] = math.nan
    row["min_distance_frame"] = pd.NA
    dist = track[["distance_m"]].to_numpy(np.float64)
    nodes = _smoothed(t, dist, weights, step_s, max_gap_s)
    if nodes:
        node_t = np.concatenate([n[2] for n in nodes])
        node_d = np.concatenate([n[3][:, 0] for n in nodes])
        k = int(np.argmin(node_d))
        row["min_distance_m"], row["min_distance_s"] = float(node_d[k]), float(node_t[k])
        row["min_distance_frame"] = _nearest_frame(track, float(node_t[k]))

    row["min_closest_pred_m"] = row["min_closest_pred_s"] = math.nan
    row["min_closest_pred_frame"] = pd.NA
    closest = track["closest_pred_m"].to_numpy(np.float64)
    if np.isfinite(closest).any():
        k = int(np.nanargmin(closest))
        row["min_closest_pred_m"] = float(closest[k])
        row["min_closest_pred_s"] = float(t[k] + float(track["closest_pred_s"].iloc[k]))
        row["min_closest_pred_frame"] = int(track["frame"].iloc[k])
    return row


def smoothed_paths(
    rows: pd.DataFrame, step_s: float = STEP_S, max_gap_s: float = MAX_GAP_S
) -> dict[int, list[Segment]]:
    """Each track's smoothed ground path, as the per-person summary computes it: per segment
    (split at gaps over ``max_gap_s``) the times of its first and last rows, the node times and
    the node positions (K, 2). The zones count on these (:mod:`mtvideo.zones.paths`)."""
    out: dict[int, list[Segment]] = {}
    if rows.empty:
        return out
    ordered = rows.sort_values(["track_id", "frame"], kind="stable")
    for tid, track in ordered.groupby("track_id", sort=True):
        t = track["time_s"].to_numpy(np.float64)
        xy = track[["bev_x_m", "bev_y_m"]].to_numpy(np.float64)
        pieces = _smoothed(t, xy, _row_weights(track), step_s, max_gap_s)
        if pieces:
            out[int(tid)] = pieces
    return out


def empty_people() -> pd.DataFrame:
    """A per-person table with no rows and the right columns and dtypes."""
    return pd.DataFrame({name: pd.Series(dtype=dtype) for name, dtype in PEOPLE_COLUMNS})


def people_table(
    rows: pd.DataFrame, step_s: float = STEP_S, max_gap_s: float = MAX_GAP_S
) -> pd.DataFrame:
    """One row per track of the per-frame table ``rows`` (as ``mtvideo process`` writes it).

    Columns and dtypes are :data:`PEOPLE_COLUMNS`, sorted by ``track_id``; how the noise is
    handled is in the module docstring. Rows with empty positions count in ``rows`` and the
    first/last frame but not in the path.

    Raises:
        InputError: ``rows`` lacks one of :data:`INPUT_COLUMNS`.
    """
    if step_s <= 0 or max_gap_s <= 0:
        raise ValueError(f"step_s and max_gap_s must be positive, got {step_s}, {max_gap_s}")
    missing = [n for n in INPUT_COLUMNS if n not in rows.columns and n not in OPTIONAL_COLUMNS]
    if missing:
        raise InputError(f"the trajectory table lacks the columns {', '.join(missing)}")
    if rows.empty:
        return empty_people()
    ordered = rows.sort_values(["track_id", "frame"], kind="stable")
    people = [
        _one_person(track, step_s, max_gap_s) for _, track in ordered.groupby("track_id", sort=True)
    ]
    table = pd.DataFrame(people, columns=[name for name, _ in PEOPLE_COLUMNS])
    return table.astype(dict(PEOPLE_COLUMNS)).reset_index(drop=True)


def combine_people(tables: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """The per-person tables of several videos in one, with a leading ``video`` column.

    ``tables`` maps each video's name (as the batch reports it) to its per-person table; the
    videos keep the mapping's order.
    """
    parts = [table.assign(video=video) for video, table in tables.items() if not table.empty]
    columns = ["video", *(name for name, _ in PEOPLE_COLUMNS)]
    if not parts:
        return empty_people().assign(video=pd.Series(dtype="object"))[columns]
    combined = pd.concat(parts, ignore_index=True)[columns]
    return combined.astype(dict(PEOPLE_COLUMNS))


def _rounded(table: pd.DataFrame) -> pd.DataFrame:
    decimals = {
        name: TIME_DECIMALS if name.endswith("_s") else CSV_DECIMALS
        for name, dtype in PEOPLE_COLUMNS
        if dtype.startswith("float")
    }
    return table.round({k: v for k, v in decimals.items() if k in table.columns})


def write_people_csv(table: pd.DataFrame, path: str | Path) -> None:
    """Write a per-person table (or a combined one) as CSV, atomically; empty cells for NaN."""
    with atomic_path(path) as tmp:
        _rounded(table).to_csv(tmp, index=False, na_rep="", lineterminator="\n")


def write_people_parquet(table: pd.DataFrame, path: str | Path) -> None:
    """Write a per-person table as Parquet (full precision, nulls for NaN), atomically."""
    with atomic_path(path) as tmp:
        table.to_parquet(tmp, index=False, compression="zstd")
