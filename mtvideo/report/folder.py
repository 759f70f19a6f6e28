"""``report.html`` of a folder run: one line per video with a link to its report, the totals,
and every video's zone and line counts. It reads the videos' own outputs, so its numbers are
theirs."""

from __future__ import annotations

import json
import os
from html import escape
from pathlib import Path

import pandas as pd

from mtvideo.io_utils import atomic_open
from mtvideo.report.page import page, section, table
from mtvideo.report.video import line_counts

SUFFIX = ".report.html"
#: the zones table's columns the folder report repeats (each video's report has them all)
ZONE_SHOWN = (
    "zone",
    "entries",
    "exits",
    "people",
    "visits",
    "dwell_mean_s",
    "dwell_median_s",
    "peak_occupancy",
)


def _stem(report: Path) -> str:
    return str(report)[: -len(SUFFIX)] if str(report).endswith(SUFFIX) else str(report)


def _table(stem: str, name: str) -> pd.DataFrame | None:
    csv, parquet = Path(f"{stem}.{name}.csv"), Path(f"{stem}.{name}.parquet")
    if csv.is_file():
        return pd.read_csv(csv, dtype=str, keep_default_na=False)
    if parquet.is_file():
        return pd.read_parquet(parquet).astype(str)
    return None


def _video_line(name: str, report: Path, target: Path) -> tuple[list[str], dict]:
    stem = _stem(report)
    summary = json.loads(Path(f"{stem}.summary.json").read_text(encoding="utf-8"))
    people, crossings = _table(stem, "people"), _table(stem, "crossings")
    zones = _table(stem, "zones")
    counted = 0 if crossings is None else int((crossings["split"].astype(int) == 0).sum())
    entries = 0 if zones is None else int(zones["entries"].astype(int).sum())
    duration = float(summary.get("input", {}).get("duration_s") or 0.0)
    frames = int(summary.get("counts", {}).get("frames", 0))
    n_people = 0 if people is None else len(people)
    link = os.path.relpath(report, target.parent)
    cells = [
        f'<a href="{escape(link)}">{escape(name)}</a>',
        f"{duration:.1f}",
        str(frames),
        str(n_people),
        str(counted),
        str(entries),
    ]
    totals = {
        "duration": duration,
        "frames": frames,
        "people": n_people,
        "crossings": counted,
        "entries": entries,
    }
    return cells, {"totals": totals, "zones": zones, "crossings": crossings}


def render_folder_report(sources: list[tuple[str, Path]], target: Path) -> str:
    """The folder report's page for the videos ``sources`` (name, its report's path)."""
    lines, zone_rows, line_rows = [], [], []
    total = {"duration": 0.0, "frames": 0, "people": 0, "crossings": 0, "entries": 0}
    for name, report in sources:
        cells, parts = _video_line(name, report, target)
        lines.append(cells)
        for key, value in parts["totals"].items():
            total[key] += value
        if parts["zones"] is not None:
            shown = parts["zones"][[c for c in ZONE_SHOWN if c in parts["zones"].columns]]
            zone_rows += [
                [escape(name), *(escape(str(v)) for v in row)]
                for row in shown.itertuples(index=False)
            ]
            zone_header = list(shown.columns)
        if parts["crossings"] is not None:
            line_rows += [
                [escape(name), *(escape(c) for c in row)] for row in line_counts(parts["crossings"])
            ]
    lines.append(
        [
            "<b>total</b>",
            f"{total['duration']:.1f}",
            str(total["frames"]),
            str(total["people"]),
            str(total["crossings"]),
            str(total["entries"]),
        ]
    )
    header = ["video", "duration (s)", "frames", "people", "line crossings", "zone entries"]
    sections = [section("Videos", table(header, lines, True, "videos", raw_html=True), "videos")]
    if zone_rows:
        sections.append(
            section(
                "Zones",
                table(["video", *zone_header], zone_rows, True, "zones", raw_html=True),
                "zones",
            )
        )
    if line_rows:
        head = ["video", "line", "direction", "crossings", "splits"]
        sections.append(
            section("Lines", table(head, line_rows, True, "lines", raw_html=True), "lines")
        )
    intro = f"<p>{len(sources)} videos. Each name links to that video's own report.</p>"
    return page(f"mtvideo folder report: {target.parent.name or target.parent}", intro, sections)


def write_folder_report(target: Path, sources: list[tuple[str, Path]]) -> None:
    """Write ``target`` (the folder's ``report.html``) atomically."""
    html = render_folder_report(sources, target)
    with atomic_open(target) as fh:
        fh.write(html)
