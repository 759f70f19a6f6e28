"""Counts from a ``process`` output against the same counts from 3D ground truth.

The ground truth's people are counted by exactly the rules the tool's tracks are
(:func:`~mtvideo.zones.tables.count_zones` on their smoothed paths), in the ground truth's
own world frame: its pixel shapes go through the true camera (``camera_truth``, by default the
run's own camera, which is the truth for a calibrated run). Frames and times line up as in
``evaluate-trajectories`` (:func:`mtvideo.evaluation.trajectories.resolve_frames`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mtvideo.camera import Camera
from mtvideo.errors import InputError
from mtvideo.evaluation.gt3d import GroundTruth3D
from mtvideo.evaluation.tracks_csv import ToolTracks
from mtvideo.evaluation.trajectories import resolve_frames
from mtvideo.zones.ground import ground_zones
from mtvideo.zones.model import ZoneFile
from mtvideo.zones.tables import ZoneCounts, count_zones

ZONE_FIELDS = (
    "entries",
    "exits",
    "people",
    "visits",
    "dwell_mean_s",
    "dwell_median_s",
    "dwell_p95_s",
    "peak_occupancy",
)
DIRECTIONS = ("positive", "negative")


def tool_rows(tracks: ToolTracks) -> pd.DataFrame:
    """The per-frame columns the counting reads, from a tracks CSV."""
    names = ["frame", "time_s", "track_id", "bev_x_m", "bev_y_m", "loc_sigma_m"]
    return pd.DataFrame({n: tracks[n] for n in names if n in tracks.columns})


def truth_rows(gt: GroundTruth3D, start_frame: int, fps: float, first: int, last: int):
    """The ground truth as a per-frame table in clip frames and the run's time base, limited to
    the frames the run covered."""
    clip = gt.frames - 1 - start_frame
    keep = (clip >= first) & (clip <= last)
    return pd.DataFrame(
        {
            "frame": clip[keep].astype(np.int64),
            "time_s": clip[keep] / fps,
            "track_id": gt.ids[keep].astype(np.int64),
            "bev_x_m": gt.xy[keep, 0],
            "bev_y_m": gt.xy[keep, 1],
        }
    )


def _line_counts(counts: ZoneCounts, name: str) -> dict[str, int]:
    rows = counts.crossings[(counts.crossings["line"] == name) & (counts.crossings["split"] == 0)]
    return {d: int((rows["direction"] == d).sum()) for d in DIRECTIONS}


def _zone_values(counts: ZoneCounts, name: str) -> dict[str, float]:
    row = counts.zones[counts.zones["zone"] == name].iloc[0]
    return {f: float(row[f]) for f in ZONE_FIELDS}


def _relative(tool: float, truth: float) -> float:
    return (tool - truth) / truth if truth and math.isfinite(truth) else math.nan


def evaluate_zones(
    zones: ZoneFile,
    tracks: ToolTracks,
    gt: GroundTruth3D,
    start_frame: int = 0,
    fps: float | None = None,
    camera_truth: Camera | None = None,
    bin_s: float = 10.0,
) -> dict:
    """Per line and direction the crossings, per zone the entries, exits, people and dwell, of
    the tool's tracks and of the ground truth, side by side."""
    frames = resolve_frames(tracks, start_frame, fps)
    run_camera = tracks.summary_camera()
    if run_camera is None and any(s.units == "px" for s in zones.shapes):
        raise InputError(
            "the run's summary.json (its camera) is needed to place the pixel shapes",
            tracks.path,
        )
    truth_camera = camera_truth or run_camera
    size = run_camera.image_size if run_camera is not None else None
    mine = count_zones(ground_zones(zones, run_camera, size), tool_rows(tracks), bin_s)
    truth_table = truth_rows(gt, frames.start_frame, frames.fps, frames.first, frames.last)
    if truth_table.empty:
        raise InputError("no ground-truth row falls in the frames the run covered", tracks.path)
    theirs = count_zones(ground_zones(zones, truth_camera, size), truth_table, bin_s)
    lines = []
    for line in zones.lines:
        tool, truth = _line_counts(mine, line.name), _line_counts(theirs, line.name)
        for d in DIRECTIONS:
            lines.append({"line": line.name, "direction": d, "tool": tool[d], "truth": truth[d],
                          "diff": tool[d] - truth[d]})  # fmt: skip
    out_zones = []
    for zone in zones.zones:
        tool, truth = _zone_values(mine, zone.name), _zone_values(theirs, zone.name)
        for f in ZONE_FIELDS:
            out_zones.append({"zone": zone.name, "field": f, "tool": tool[f], "truth": truth[f],
                              "rel_diff": _relative(tool[f], truth[f])})  # fmt: skip
    return {
        "fps": frames.fps,
        "frames": [frames.first, frames.last],
        "truth_camera": truth_camera.source if truth_camera else None,
        "lines": lines,
        "zones": out_zones,
    }


def zone_tables(res: dict) -> list:
    """The result as two rich tables: lines (per direction) and zones (per quantity)."""
    from rich import box
    from rich.table import Table

    lines = Table(title="line crossings: tool vs ground truth", box=box.SIMPLE_HEAD)
    for name in ("line", "direction", "tool", "truth", "diff"):
        lines.add_column(name, justify="left" if name in ("line", "direction") else "right")
    for r in res["lines"]:
        lines.add_row(r["line"], r["direction"], str(r["tool"]), str(r["truth"]), f"{r['diff']:+d}")
    zones = Table(title="zones: tool vs ground truth", box=box.SIMPLE_HEAD)
    for name in ("zone", "quantity", "tool", "truth", "difference"):
        zones.add_column(name, justify="left" if name in ("zone", "quantity") else "right")
    for r in res["zones"]:
        rel = r["rel_diff"]
        diff = f"{100 * rel:+.1f} %" if math.isfinite(rel) else "–"
        zones.add_row(r["zone"], r["field"], f"{r['tool']:.4g}", f"{r['truth']:.4g}", diff)
    return [lines, zones]
