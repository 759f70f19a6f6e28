"""The per-person tables as sinks: ``<stem>.people.csv`` and ``<stem>.people.parquet``.

They collect the few per-frame columns :func:`~mtvideo.outputs.people.people_table` reads and
summarise them when the run ends, so they always agree with the per-frame table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mtvideo.outputs.people import INPUT_COLUMNS, people_table, write_people_csv
from mtvideo.outputs.people import write_people_parquet as _write_parquet
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.pipeline.sinks.files import FinalFileSink
from mtvideo.video.frame import Frame


class PeopleSink(FinalFileSink):
    def __init__(self, path: Path, write_table) -> None:
        super().__init__(path, self._render)
        self._write_table = write_table
        self._chunks: list[dict[str, np.ndarray]] = []

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        if trajectories is not None and len(trajectories):
            cols = trajectories.columns(keypoints=False)
            self._chunks.append({name: cols[name] for name in INPUT_COLUMNS})

    def _render(self, record: RunRecord, tmp: Path) -> None:
        if self._chunks:
            rows = pd.DataFrame(
                {n: np.concatenate([c[n] for c in self._chunks]) for n in INPUT_COLUMNS}
            )
        else:
            rows = pd.DataFrame({n: pd.Series(dtype="float64") for n in INPUT_COLUMNS})
        self._write_table(people_table(rows), tmp)


def open_people_csv(path: Path, ctx: RunContext) -> PeopleSink:
    return PeopleSink(path, write_people_csv)


def open_people_parquet(path: Path, ctx: RunContext) -> PeopleSink:
    return PeopleSink(path, _write_parquet)
