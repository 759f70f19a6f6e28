"""Crossings, visits and occupancy, decided on the smoothed paths with hysteresis.

The rules (docs/zones.md has them with their reasons):

* **Side.** Each node of a path has a signed distance to the line (positive on its left) or to
  the zone's edge (positive inside). A node is decided only when that distance is beyond the
  band of ``hysteresis_m``, and for a line only when its foot lies between the line's two ends;
  otherwise it keeps the side of the last decided node.
* **Crossing.** A line is crossed when the decided side changes and the path between the two
  decided nodes meets the line between its ends. It is timed where the path last went over the
  line before the new side was decided, linearly between the two nodes there; ``speed_mps`` is
  that node step's speed. Crossing to the positive side is ``positive``.
* **Visit.** A zone is entered when the decided side changes from outside to inside and left
  when it changes back, timed as crossings are. A piece of path whose first decided node is
  inside starts a visit at its first row, one whose last decided node is inside ends one at its
  last row: those are not entries or exits. Dwell is a visit's end minus its start.
* **Gaps.** A bridged gap (:mod:`mtvideo.zones.paths`) is walked by a straight step, so it
  counts once. Across an unbridged gap nothing is counted: a track's side change there is a
  ``split`` crossing row, and a visit still open where a person was lost (before the clip's
  end) is counted in ``splits``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.zones.geometry import (
    line_signed_distance,
    path_meets_polyline,
    polygon_signed_distance,
)
from mtvideo.zones.model import Shape
from mtvideo.zones.paths import PersonPath

POSITIVE, NEGATIVE = "positive", "negative"
#: a person last seen this long before the clip's end was lost there, not cut off by the end
LOST_BEFORE_END_S = 0.5


@dataclass(frozen=True)
class Crossing:
    track_id: int
    line: str
    direction: str
    time_s: float
    frame: int
    speed_mps: float
    x_m: float
    y_m: float
    gap_s: float
    split: bool


@dataclass(frozen=True)
class Visit:
    track_id: int  # the person's first track
    zone: str
    start_s: float
    end_s: float
    entered: bool
    exited: bool
    split: bool  # ended where an unbridged gap began

    @property
    def dwell_s(self) -> float:
        return self.end_s - self.start_s


def decided_sides(d: np.ndarray, usable: np.ndarray, band: float) -> np.ndarray:
    """+1 / −1 where a node is beyond the band on either side (and usable), 0 elsewhere."""
    side = np.where(d > band, 1, np.where(d < -band, -1, 0))
    return np.where(usable, side, 0)


def _changes(side: np.ndarray) -> list[tuple[int, int]]:
    """(i, j): the decided node i and the next decided node j on the other side."""
    out, last = [], None
    for j in np.flatnonzero(side):
        if last is not None and side[j] != side[last]:
            out.append((int(last), int(j)))
        last = j
    return out


def _over(t: np.ndarray, xy: np.ndarray, d: np.ndarray, i: int, j: int):
    """Time, place and node-step speed where the path last went over zero between i and j."""
    k = i
    for m in range(i, j):
        if d[m] == 0 or np.sign(d[m]) != np.sign(d[m + 1]):
            k = m
    f = 0.0 if d[k] == d[k + 1] else float(d[k] / (d[k] - d[k + 1]))
    f = min(max(f, 0.0), 1.0)
    dt = t[k + 1] - t[k]
    speed = float(np.linalg.norm(xy[k + 1] - xy[k]) / dt) if dt > 0 else np.nan
    return float(t[k] + f * dt), xy[k] + f * (xy[k + 1] - xy[k]), speed


def line_sides(path: PersonPath, line: Shape, band: float) -> np.ndarray:
    """The decided side of each node of ``path`` for ``line``."""
    d, within = line_signed_distance(path.xy, line.points)
    return decided_sides(d, within, band)


def line_crossings(path: PersonPath, line: Shape, band: float) -> list[Crossing]:
    """Every crossing of ``line`` by one person, in time order."""
    out: list[Crossing] = []
    t, xy = path.t, path.xy
    d, within = line_signed_distance(xy, line.points)
    side = decided_sides(d, within, band)
    for i, j in _changes(side):
        if not path_meets_polyline(xy[i : j + 1], line.points):
            continue  # went round an end of the line
        when, where, speed = _over(t, xy, d, i, j)
        out.append(
            Crossing(
                path.piece_at(when).track_id, line.name, POSITIVE if side[j] > 0 else NEGATIVE,
                when, path.frame_at(when), speed, float(where[0]), float(where[1]),
                path.gap_at(when), False,
            )
        )  # fmt: skip
    return out


def split_crossing(a: PersonPath, b: PersonPath, line: Shape, band: float) -> Crossing | None:
    """The side change of ``line`` across the unbridged gap from path ``a`` to path ``b`` of
    the same track, if there is one (a ``split`` row: not counted)."""
    before = [s for s in line_sides(a, line, band) if s]
    after = [s for s in line_sides(b, line, band) if s]
    step = np.stack([a.xy[-1], b.xy[0]])
    if not (before and after and before[-1] != after[0]):
        return None
    if not path_meets_polyline(step, line.points):
        return None
    when = 0.5 * (a.end_s + b.start_s)
    direction = POSITIVE if after[0] > 0 else NEGATIVE
    return Crossing(
        b.track_id, line.name, direction, when, b.frame_at(when), np.nan, np.nan, np.nan,
        b.start_s - a.end_s, True,
    )  # fmt: skip


def zone_visits(path: PersonPath, zone: Shape, band: float, clip_end_s: float) -> list[Visit]:
    """Every visit of ``zone`` by one person, in time order. A visit still open where the
    person was lost before ``clip_end_s`` is a split."""
    out: list[Visit] = []
    t, xy = path.t, path.xy
    d = polygon_signed_distance(xy, zone.points)
    side = decided_sides(d, np.ones(len(d), bool), band)
    decided = np.flatnonzero(side)
    if not len(decided):
        return out
    start = path.start_s if side[decided[0]] > 0 else None
    entered = False
    for i, j in _changes(side):
        when, _, _ = _over(t, xy, d, i, j)
        if side[j] > 0:
            start, entered = when, True
        else:
            out.append(Visit(path.track_id, zone.name, start, when, entered, True, False))
            start = None
    if start is not None:
        lost = path.end_s < clip_end_s - LOST_BEFORE_END_S
        out.append(Visit(path.track_id, zone.name, start, path.end_s, entered, False, lost))
    return out
