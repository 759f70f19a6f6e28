"""The fixed column schema of the per-frame trajectory tables.

One row per (frame, track). Every column is a plain number, so the CSV opens in any spreadsheet.
Empty cells (CSV) or nulls (Parquet) mean "not available", e.g. the prediction columns of a track
with fewer than 4 observed steps, whose ``predicted`` column is 0.

Coordinates: ``bev_x_m``, ``bev_y_m`` and ``pred*_m`` are world/BEV metres on the ground (with a
calibrated camera, the calibration's world frame; without one, camera-centred with X to the right
and Y forward). ``heading_deg`` is the walking direction in that frame, counter-clockwise from +X.
``closest_pred_m`` is the smallest predicted ground distance to the camera over the next 3 s and
``closest_pred_s`` how many seconds ahead it occurs.
"""

from __future__ import annotations

from mtvideo.pose.types import COCO_KEYPOINTS

PRED_STEPS = 6
PRED_DT_S = 0.5

BASE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("frame", "int64"),
    ("time_s", "float64"),
    ("track_id", "int64"),
    ("x1", "float32"),
    ("y1", "float32"),
    ("x2", "float32"),
    ("y2", "float32"),
    ("score", "float32"),
    ("bev_x_m", "float64"),
    ("bev_y_m", "float64"),
    ("distance_m", "float32"),
    ("loc_sigma_m", "float32"),
    ("speed_mps", "float32"),
    ("heading_deg", "float32"),
    ("n_obs", "int64"),
    ("predicted", "int64"),
    *((f"pred{k}_{axis}_m", "float64") for k in range(1, PRED_STEPS + 1) for axis in ("x", "y")),
    ("closest_pred_m", "float32"),
    ("closest_pred_s", "float32"),
)

KEYPOINT_COLUMNS: tuple[tuple[str, str], ...] = tuple(
    (f"{name}_{part}", "float32") for name in COCO_KEYPOINTS for part in ("x", "y", "c")
)

#: decimals written to the CSV per column (the Parquet file keeps full precision)
CSV_DECIMALS = {"time_s": 4, "x1": 1, "y1": 1, "x2": 1, "y2": 1, "score": 3}


def columns(keypoints: bool, pred_steps: int = PRED_STEPS) -> tuple[tuple[str, str], ...]:
    """(name, dtype) of every column for a model predicting ``pred_steps`` steps, with the 51
    keypoint columns when asked for."""
    base = BASE_COLUMNS
    if pred_steps != PRED_STEPS:
        pred = tuple((f"pred{k}_{a}_m", "float64") for k in range(1, pred_steps + 1) for a in "xy")
        start = BASE_COLUMNS.index(("pred1_x_m", "float64"))
        base = BASE_COLUMNS[:start] + pred + BASE_COLUMNS[start + 2 * PRED_STEPS :]
    return base + (KEYPOINT_COLUMNS if keypoints else ())


def csv_decimals(name: str) -> int:
    if name in CSV_DECIMALS:
        return CSV_DECIMALS[name]
    if name.endswith(("_x", "_y")):
        return 1
    if name.endswith("_c"):
        return 3
    return 3
