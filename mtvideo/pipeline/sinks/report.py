"""The report as a sink: ``<stem>.report.html``, written after the summary (it shows the
camera the summary records) and before the manifest (which records its size).

It keeps the per-frame rows it draws, and a copy of the analysed frame with the most people;
the tables it shows are read back from the other sinks' finished files.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from mtvideo.io_utils import atomic_open
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.pipeline.sinks.files import FinalFileSink
from mtvideo.video.frame import Frame
from mtvideo.zones.ground import run_zones

COLUMNS = ("frame", "time_s", "track_id", "bev_x_m", "bev_y_m", "x1", "y1", "x2", "y2")


def read_cells(record: RunRecord, name: str, write_csv) -> pd.DataFrame | None:
    """A finished table of this run as text cells: its CSV, or its Parquet twin written as
    that CSV would be (``write_csv``); None when the run wrote neither."""
    csv, parquet = record.temps.get(f"{name}_csv"), record.temps.get(f"{name}_parquet")
    if csv is not None:
        return pd.read_csv(csv, dtype=str, keep_default_na=False)
    if parquet is None:
        return None
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{name}.csv"
        write_csv(pd.read_parquet(parquet), path)
        return pd.read_csv(path, dtype=str, keep_default_na=False)


class ReportSink(FinalFileSink):
    def __init__(self, path: Path, ctx: RunContext) -> None:
        super().__init__(path, self._render_report)
        self._ctx = ctx
        self._ground = run_zones(ctx.settings.zones.file, ctx.camera, ctx.size)
        self._chunks: list[dict[str, np.ndarray]] = []
        self._frame: np.ndarray | None = None
        self._most = -1

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        if trajectories is None:
            return
        if len(trajectories) > self._most:
            self._most, self._frame = len(trajectories), np.array(frame.image, copy=True)
        if len(trajectories):
            cols = trajectories.columns(keypoints=False)
            self._chunks.append({n: cols[n] for n in COLUMNS})

    def _rows(self) -> pd.DataFrame:
        if not self._chunks:
            return pd.DataFrame({n: pd.Series(dtype="float64") for n in COLUMNS})
        return pd.DataFrame({n: np.concatenate([c[n] for c in self._chunks]) for n in COLUMNS})

    def _render_report(self, record: RunRecord, tmp: Path) -> None:
        from mtvideo.outputs.people import write_people_csv
        from mtvideo.report.video import VideoReport, render_video_report
        from mtvideo.zones.tables import write_csv

        people = read_cells(record, "people", write_people_csv)
        report = VideoReport(
            title=self._ctx.video.name,
            summary=record.summary,
            rows=self._rows(),
            frame_rgb=self._frame,
            camera=self._ctx.camera,
            ground=self._ground,
            people=people if people is not None else pd.DataFrame(),
            zones=read_cells(record, "zones", write_csv),
            crossings=read_cells(record, "crossings", write_csv),
        )
        with atomic_open(tmp) as fh:
            fh.write(render_video_report(report))


def open_report(path: Path, ctx: RunContext) -> ReportSink:
    return ReportSink(path, ctx)
