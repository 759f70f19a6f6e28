"""The zones' tables as sinks: ``<stem>.crossings.csv``, ``<stem>.zones.csv`` and
``<stem>.occupancy.csv``, and their Parquet twins.

Each collects the few per-frame columns the counting reads and counts when the run ends, on the
zones mapped through the run's camera (:func:`mtvideo.zones.ground.run_zones`), so every table
agrees with the per-frame table and with each other.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.pipeline.sinks.files import FinalFileSink
from mtvideo.video.frame import Frame
from mtvideo.zones.ground import GroundZones, run_zones
from mtvideo.zones.tables import ZoneCounts, count_zones, write_csv, write_parquet

#: the per-frame columns the counting reads
COLUMNS = ("frame", "time_s", "track_id", "bev_x_m", "bev_y_m", "loc_sigma_m")


class RowCollector:
    """The counting's columns of every analysed frame, as one table at the end."""

    def __init__(self) -> None:
        self._chunks: list[dict[str, np.ndarray]] = []

    def add(self, trajectories: Trajectories | None) -> None:
        if trajectories is not None and len(trajectories):
            cols = trajectories.columns(keypoints=False)
            self._chunks.append({name: cols[name] for name in COLUMNS})

    def table(self) -> pd.DataFrame:
        if not self._chunks:
            return pd.DataFrame({n: pd.Series(dtype="float64") for n in COLUMNS})
        return pd.DataFrame({n: np.concatenate([c[n] for c in self._chunks]) for n in COLUMNS})


class ZoneTableSink(FinalFileSink):
    """One zones table, counted from the run's rows when it ends."""

    def __init__(
        self,
        path: Path,
        ground: GroundZones,
        bin_s: float,
        pick: Callable[[ZoneCounts], pd.DataFrame],
        write_table: Callable[[pd.DataFrame, Path], None],
    ) -> None:
        super().__init__(path, self._write)
        self._rows = RowCollector()
        self._ground, self._bin_s = ground, bin_s
        self._pick, self._write_table = pick, write_table

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        self._rows.add(trajectories)

    def _write(self, record: RunRecord, tmp: Path) -> None:
        counts = count_zones(self._ground, self._rows.table(), self._bin_s)
        self._write_table(self._pick(counts), tmp)


def _opener(pick: Callable[[ZoneCounts], pd.DataFrame], writer) -> Callable:
    def open_table(path: Path, ctx: RunContext) -> ZoneTableSink:
        ground = run_zones(ctx.settings.zones.file, ctx.camera, ctx.size)
        assert ground is not None  # the sink is enabled by --zones
        return ZoneTableSink(path, ground, ctx.settings.zones.bin_s, pick, writer)

    return open_table


def _crossings(c: ZoneCounts) -> pd.DataFrame:
    return c.crossings


def _zones(c: ZoneCounts) -> pd.DataFrame:
    return c.zones


def _occupancy(c: ZoneCounts) -> pd.DataFrame:
    return c.occupancy


open_crossings_csv = _opener(_crossings, write_csv)
open_crossings_parquet = _opener(_crossings, write_parquet)
open_zones_csv = _opener(_zones, write_csv)
open_zones_parquet = _opener(_zones, write_parquet)
open_occupancy_csv = _opener(_occupancy, write_csv)
open_occupancy_parquet = _opener(_occupancy, write_parquet)
