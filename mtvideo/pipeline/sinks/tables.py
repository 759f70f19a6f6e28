"""The per-frame trajectory tables as sinks: ``<stem>.tracks.csv`` and ``<stem>.tracks.parquet``.

The Parquet file always carries the 51 keypoint columns; the CSV only with ``--keypoints``.
"""

from __future__ import annotations

import json
from pathlib import Path

from mtvideo.outputs import schema
from mtvideo.outputs.tables import CsvSink, ParquetSink
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.video.frame import Frame


class _TableSink:
    def __init__(self, table: CsvSink | ParquetSink, keypoints: bool) -> None:
        self._table = table
        self._keypoints = keypoints
        self.path = table.path

    @property
    def temp_path(self) -> Path:
        return self._table.temp_path

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        if trajectories is not None:
            self._table.write(trajectories.columns(self._keypoints))

    def finish(self, record: RunRecord) -> None:
        self._table.finish()

    def commit(self) -> None:
        self._table.commit()

    def abort(self) -> None:
        self._table.abort()


def open_csv(path: Path, ctx: RunContext) -> _TableSink:
    keypoints = ctx.settings.output.keypoints
    return _TableSink(CsvSink(path, schema.columns(keypoints, ctx.pred_steps)), keypoints)


def open_parquet(path: Path, ctx: RunContext) -> _TableSink:
    meta = {"mtvideo": json.dumps(ctx.metadata, default=str)}
    return _TableSink(ParquetSink(path, schema.columns(True, ctx.pred_steps), meta), True)
