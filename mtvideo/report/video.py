"""``<stem>.report.html``: one video's report, built from the run's own outputs.

The tables are read from the files the run wrote (or, with Parquet only, written as the CSV
writer would write them), so every number in the report is the CSVs'. The figures come from the
per-frame rows, the frame with the most people, the zones on the ground and the camera.
"""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

import numpy as np
import pandas as pd

from mtvideo.camera import Camera
from mtvideo.report import figures
from mtvideo.report.page import figure_row, page, section, table
from mtvideo.zones.ground import GroundZones

PEOPLE_SHOWN = (
    "track_id",
    "first_s",
    "last_s",
    "duration_s",
    "path_length_m",
    "mean_speed_mps",
    "p95_speed_mps",
    "entry_x_m",
    "entry_y_m",
    "exit_x_m",
    "exit_y_m",
    "min_distance_m",
)


@dataclass
class VideoReport:
    """What one video's report shows. Tables are text cells as the CSVs have them."""

    title: str
    summary: dict
    rows: pd.DataFrame  # frame, time_s, track_id, bev_x_m, bev_y_m, x1, y1, x2, y2
    frame_rgb: np.ndarray | None
    camera: Camera
    ground: GroundZones | None
    people: pd.DataFrame
    zones: pd.DataFrame | None = None
    crossings: pd.DataFrame | None = None


def line_counts(crossings: pd.DataFrame) -> list[list[str]]:
    """Per line and direction: the crossings counted and the splits (not counted)."""
    out = []
    for (line, direction), rows in crossings.groupby(["line", "direction"], sort=True):
        split = rows["split"].astype(int) == 1
        out.append([str(line), str(direction), str(int((~split).sum())), str(int(split.sum()))])
    return out


def _cells(frame: pd.DataFrame, columns) -> list[list[str]]:
    cols = [c for c in columns if c in frame.columns]
    return [[str(v) for v in row] for row in frame[cols].itertuples(index=False)]


def camera_rows(summary: dict, camera: Camera) -> list[list[str]]:
    """The camera as the run used it: where it came from, its field of view and pose, and
    the self-calibration's estimate with its uncertainty."""
    from mtvideo.calibration.geometry import hfov_from_focal, simple_pose_of

    info = summary.get("camera", {})
    selfcal = info.get("self_calibration") or {}
    if selfcal.get("ok"):
        kind = "self-calibrated from the people in the video"
    elif not camera.pose_known:
        kind = "assumed (level default camera)"
    else:
        kind = "given (camera file)"
    height, pitch, roll = simple_pose_of(camera)
    width = camera.image_size[0] if camera.image_size else 2 * camera.K[0, 2]
    rows = [
        ["camera", kind, ""],
        ["source", str(camera.source), ""],
        ["horizontal FOV (deg)", f"{hfov_from_focal(camera.K[0, 0], width):.2f}", ""],
        ["height (m)", f"{height:.2f}", ""],
        ["pitch down (deg)", f"{pitch:.2f}", ""],
        ["roll (deg)", f"{roll:.2f}", ""],
    ]
    for key in ("hfov_deg", "height_m", "pitch_deg", "roll_deg", "k1"):
        value, std = selfcal.get(key), selfcal.get(f"{key}_std")
        if value is None:
            continue
        band = selfcal.get(f"{key}_68")
        text = f"± {std:.3g}" if std is not None else ""
        if band:
            text += f" (68 %: {band[0]:.4g} to {band[1]:.4g})"
        rows.append([f"estimate {key}", f"{value:.4g}", text])
    if not selfcal.get("ok") and selfcal.get("reason"):
        rows.append(["self-calibration", "not used", str(selfcal["reason"])])
    return rows


def _intro(report: VideoReport) -> str:
    s = report.summary
    counts, inp = s.get("counts", {}), s.get("input", {})
    duration = inp.get("duration_s")
    dur = f"{duration:.1f} s" if isinstance(duration, int | float) else "?"
    return (
        f"<p>{escape(report.title)}: {dur}, "
        f"{counts.get('frames', '?')} frames, {counts.get('tracks', '?')} tracks "
        f"(mtvideo {escape(str(s.get('mtvideo_version', '')))}). Positions are metres on the "
        "ground in the run's world frame.</p>"
    )


def _counts_section(report: VideoReport) -> str:
    if report.zones is None or report.crossings is None:
        return section("Zones and lines", "<p>No zones file (<code>--zones</code>).</p>", "counts")
    zone_table = table(
        list(report.zones.columns), _cells(report.zones, report.zones.columns), table_id="zones"
    )
    lines = table(
        ["line", "direction", "crossings", "splits"],
        line_counts(report.crossings),
        table_id="lines",
    )
    every = table(
        list(report.crossings.columns),
        _cells(report.crossings, report.crossings.columns),
        True,
        "crossings",
    )
    body = f"<h3>Zones</h3>{zone_table}<h3>Lines</h3>{lines}<h3>Every crossing</h3>{every}"
    return section("Zones and lines", body, "counts")


def render_video_report(report: VideoReport) -> str:
    """The whole HTML page of one video."""
    rows, cam, ground = report.rows, report.camera, report.ground
    frame = (
        figures.frame_figure(report.frame_rgb, rows, ground, cam)
        if report.frame_rgb is not None
        else "<p>No frame was analysed.</p>"
    )
    speeds = pd.to_numeric(report.people.get("mean_speed_mps"), errors="coerce")
    people = table(PEOPLE_SHOWN, _cells(report.people, PEOPLE_SHOWN), True, "people")
    sections = [
        section("Frame with the trajectories", frame, "frame"),
        section("Bird's-eye view with the zones", figures.bev_figure(rows, ground, cam), "bev"),
        figure_row(
            section("People present over time", figures.presence_figure(rows), "presence"),
            section("Speeds", figures.speed_figure(np.asarray(speeds, float)), "speeds"),
        ),
        section("People (click a column to sort)", people, "people-table"),
        _counts_section(report),
        section(
            "Camera",
            table(["", "value", "uncertainty"], camera_rows(report.summary, cam)),
            "camera",
        ),
    ]
    return page(f"mtvideo report: {report.title}", _intro(report), sections)
