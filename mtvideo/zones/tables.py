"""The zones' output tables: ``<stem>.crossings.csv``, ``<stem>.zones.csv`` and
``<stem>.occupancy.csv`` (and their Parquet twins), from one :func:`count_zones` call.

* crossings: one row per crossing (and per split across an unbridged gap, ``split`` 1);
* zones: one row per zone: entries, exits, distinct people, visits and their dwell statistics,
  the visits an unbridged gap cut, and the peak number of people inside at once;
* occupancy: per zone and time bin of ``bin_s``, how many people were inside at some moment of
  the bin and how many on average over it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mtvideo.io_utils import atomic_path
from mtvideo.zones.counting import Visit, line_crossings, split_crossing, zone_visits
from mtvideo.zones.ground import GroundZones
from mtvideo.zones.paths import PersonPath, person_paths

CROSSING_COLUMNS: tuple[tuple[str, str], ...] = (
    ("track_id", "int64"),
    ("line", "object"),
    ("direction", "object"),
    ("time_s", "float64"),
    ("frame", "int64"),
    ("speed_mps", "float64"),
    ("x_m", "float64"),
    ("y_m", "float64"),
    ("gap_s", "float64"),
    ("split", "int64"),
)
ZONE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("zone", "object"),
    ("entries", "int64"),
    ("exits", "int64"),
    ("people", "int64"),
    ("visits", "int64"),
    ("splits", "int64"),
    ("dwell_mean_s", "float64"),
    ("dwell_median_s", "float64"),
    ("dwell_p95_s", "float64"),
    ("peak_occupancy", "int64"),
    ("peak_time_s", "float64"),
)
OCCUPANCY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("zone", "object"),
    ("bin_start_s", "float64"),
    ("bin_end_s", "float64"),
    ("people", "int64"),
    ("mean_occupancy", "float64"),
)
#: decimals in the CSVs (the Parquet twins keep full precision)
CSV_DECIMALS = 3


@dataclass(frozen=True)
class ZoneCounts:
    """What the zones file counted on one video."""

    crossings: pd.DataFrame
    zones: pd.DataFrame
    occupancy: pd.DataFrame
    visits: list[Visit]


def _frame(records: list[dict], columns: tuple[tuple[str, str], ...]) -> pd.DataFrame:
    names = [n for n, _ in columns]
    if not records:
        return pd.DataFrame({n: pd.Series(dtype=t) for n, t in columns})
    return pd.DataFrame(records, columns=names).astype(dict(columns))


def peak(visits: list[Visit]) -> tuple[int, float]:
    """The most visits open at one moment, and the first time that happened (NaN if none)."""
    events = sorted([(v.start_s, 1) for v in visits] + [(v.end_s, -1) for v in visits])
    best, when, now = 0, math.nan, 0
    for t, step in events:  # at a tie an exit comes first (-1 sorts before +1)
        now += step
        if now > best:
            best, when = now, t
    return best, when


def zone_row(name: str, visits: list[Visit]) -> dict:
    """One row of the zones table from the zone's visits."""
    dwell = np.array([v.dwell_s for v in visits])
    top, when = peak(visits)
    return {
        "zone": name,
        "entries": sum(v.entered for v in visits),
        "exits": sum(v.exited for v in visits),
        "people": len({v.track_id for v in visits}),
        "visits": len(visits),
        "splits": sum(v.split for v in visits),
        "dwell_mean_s": float(dwell.mean()) if len(dwell) else math.nan,
        "dwell_median_s": float(np.median(dwell)) if len(dwell) else math.nan,
        "dwell_p95_s": float(np.percentile(dwell, 95)) if len(dwell) else math.nan,
        "peak_occupancy": top,
        "peak_time_s": when,
    }


def occupancy_rows(name: str, visits: list[Visit], span: tuple[float, float], bin_s: float):
    """Per bin of ``bin_s`` from the bin holding ``span[0]`` to the one holding ``span[1]``."""
    first = math.floor(span[0] / bin_s)
    last = max(first, math.floor(span[1] / bin_s))
    rows = []
    for k in range(first, last + 1):
        a, b = k * bin_s, (k + 1) * bin_s
        overlap = [min(b, v.end_s) - max(a, v.start_s) for v in visits]
        inside = {v.track_id for v, o in zip(visits, overlap, strict=True) if o >= 0}
        total = sum(o for o in overlap if o > 0)
        rows.append(
            {
                "zone": name,
                "bin_start_s": a,
                "bin_end_s": b,
                "people": len(inside),
                "mean_occupancy": total / bin_s,
            }
        )
    return rows


def _splits(paths: list[PersonPath], ground: GroundZones) -> list[dict]:
    """Split rows: side changes across the unbridged gaps between a track's paths."""
    out = []
    for a in paths:
        later = [b for b in paths if b.track_id == a.pieces[-1].track_id and b.start_s > a.end_s]
        if not later:
            continue
        b = min(later, key=lambda p: p.start_s)
        for line in ground.lines:
            row = split_crossing(a, b, line, ground.source.hysteresis_m)
            if row is not None:
                out.append(asdict(row))
    return out


def count_zones(ground: GroundZones, rows: pd.DataFrame, bin_s: float) -> ZoneCounts:
    """Count every line and zone on the per-frame table ``rows``."""
    band = ground.source.hysteresis_m
    paths = person_paths(rows, ground.source.bridge_gap_s)
    crossings = [asdict(c) for p in paths for x in ground.lines for c in line_crossings(p, x, band)]
    crossings += _splits(paths, ground)
    crossings.sort(key=lambda c: (c["time_s"], c["line"], c["track_id"]))
    visits: list[Visit] = []
    zone_rows, occupancy = [], []
    t = rows["time_s"].to_numpy(np.float64) if len(rows) else np.zeros(1)
    span = (float(t.min()), float(t.max()))
    for zone in ground.zones:
        mine = [v for p in paths for v in zone_visits(p, zone, band, span[1])]
        mine.sort(key=lambda v: (v.start_s, v.track_id))
        visits.extend(mine)
        zone_rows.append(zone_row(zone.name, mine))
        occupancy.extend(occupancy_rows(zone.name, mine, span, bin_s))
    return ZoneCounts(
        _frame(crossings, CROSSING_COLUMNS),
        _frame(zone_rows, ZONE_COLUMNS),
        _frame(occupancy, OCCUPANCY_COLUMNS),
        visits,
    )


def combine(tables: dict[str, pd.DataFrame], columns: tuple[tuple[str, str], ...]) -> pd.DataFrame:
    """Several videos' tables in one, with a leading ``video`` column."""
    parts = [t.assign(video=v) for v, t in tables.items() if not t.empty]
    names = ["video", *(n for n, _ in columns)]
    if not parts:
        return _frame([], (("video", "object"), *columns))
    return pd.concat(parts, ignore_index=True)[names]


def write_csv(table: pd.DataFrame, path: str | Path) -> None:
    """A zones table as CSV, atomically; empty cells for NaN."""
    floats = [c for c in table.columns if table[c].dtype.kind == "f"]
    with atomic_path(path) as tmp:
        table.round(dict.fromkeys(floats, CSV_DECIMALS)).to_csv(
            tmp, index=False, na_rep="", lineterminator="\n"
        )


def write_parquet(table: pd.DataFrame, path: str | Path) -> None:
    """A zones table as Parquet, atomically, full precision."""
    with atomic_path(path) as tmp:
        table.to_parquet(tmp, index=False, compression="zstd")
