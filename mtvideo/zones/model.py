"""The zones file: named polygons (zones) and polylines (counting lines), in metres or pixels.

It is JSON::

    {"hysteresis_m": 0.5, "bridge_gap_s": 3.0,
     "zones": [{"name": "plaza", "units": "px", "points": [[u, v], ...]}],
     "lines": [{"name": "path", "units": "m", "points": [[x, y], [x, y]]}]}

``units`` is ``m`` (the output's ground frame, metres; the default) or ``px`` (image pixels of
the video, mapped to the ground through the run's camera by :mod:`mtvideo.zones.ground`). A line
runs from its first point to its last; its positive side is on the left of that direction, as
drawn on the image or on the BEV plot. Everything a file can get wrong is refused here, once, with
one line naming the shape (docs/zones.md has the rules).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError
from mtvideo.zones.geometry import EPS, first_self_intersection, polygon_area

UNITS = ("m", "px")
#: half-width of the band around a line or a zone's edge inside which the side is not changed
DEFAULT_HYSTERESIS_M = 0.5
#: a track's gaps up to this long are bridged by a straight step; longer ones split its path
DEFAULT_BRIDGE_GAP_S = 3.0


@dataclass(frozen=True)
class Shape:
    """One zone (``closed``) or counting line, as the file gives it."""

    name: str
    kind: str  # "zone" or "line"
    units: str
    points: np.ndarray  # (N, 2)

    @property
    def closed(self) -> bool:
        return self.kind == "zone"

    @property
    def label(self) -> str:
        """How messages name the shape."""
        return f"{self.kind} {self.name!r}"


@dataclass(frozen=True)
class ZoneFile:
    """A checked zones file."""

    path: Path
    zones: tuple[Shape, ...]
    lines: tuple[Shape, ...]
    hysteresis_m: float = DEFAULT_HYSTERESIS_M
    bridge_gap_s: float = DEFAULT_BRIDGE_GAP_S

    @property
    def shapes(self) -> tuple[Shape, ...]:
        return self.zones + self.lines


def check_shape(shape: Shape, path: Path) -> None:
    """Refuse a shape that cannot be counted on: too few points, NaN, repeated points, a
    self-intersecting outline or a polygon without area. Also used on the mapped shapes."""
    pts = shape.points
    need = 3 if shape.closed else 2
    if len(pts) < need:
        what = "a polygon" if shape.closed else "a line"
        raise InputError(
            f"{shape.label}: {what} needs at least {need} points, got {len(pts)}", path
        )
    if not np.isfinite(pts).all():
        k = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise InputError(f"{shape.label}: point {k + 1} is not a finite number", path)
    ring = np.concatenate([pts, pts[:1]]) if shape.closed else pts
    steps = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    if (steps <= EPS).any():
        k = int(np.flatnonzero(steps <= EPS)[0])
        raise InputError(f"{shape.label}: point {k + 1} repeats the next one", path)
    hit = first_self_intersection(pts, shape.closed)
    if hit is not None:
        raise InputError(
            f"{shape.label} intersects itself (edges {hit[0] + 1} and {hit[1] + 1})", path
        )
    if shape.closed and abs(polygon_area(pts)) <= EPS:
        raise InputError(f"{shape.label}: the polygon has no area", path)


def _shape(item: object, kind: str, index: int, path: Path) -> Shape:
    where = f"{kind} {index + 1}"
    if not isinstance(item, dict):
        raise InputError(f"{where}: expected an object with name, units and points", path)
    name = item.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: needs a non-empty text 'name'", path)
    label = f"{kind} {name!r}"
    units = item.get("units", "m")
    if units not in UNITS:
        raise InputError(f"{label}: units must be 'm' or 'px', got {units!r}", path)
    unknown = sorted(set(item) - {"name", "units", "points"})
    if unknown:
        raise InputError(f"{label}: unknown key {unknown[0]!r}", path)
    raw = item.get("points")
    try:
        pts = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError):
        pts = np.zeros((0, 0))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"{label}: 'points' must be a list of [x, y] pairs of numbers", path)
    shape = Shape(name.strip(), kind, units, pts)
    check_shape(shape, path)
    return shape


def _positive(data: dict, key: str, default: float, path: Path) -> float:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{key} must be a number, got {value!r}", path)
    if not (math.isfinite(value) and value >= 0):
        raise InputError(f"{key} must be a finite number >= 0, got {value}", path)
    return float(value)


def read_zones(path: str | Path) -> ZoneFile:
    """Read and check a zones file; a one-line :class:`InputError` naming the problem."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("zones file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the zones file ({exc.__class__.__name__})", path) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON (line {exc.lineno}: {exc.msg})", path) from None
    if not isinstance(data, dict):
        raise InputError("expected a JSON object with 'zones' and/or 'lines'", path)
    unknown = sorted(set(data) - {"zones", "lines", "hysteresis_m", "bridge_gap_s"})
    if unknown:
        raise InputError(f"unknown key {unknown[0]!r}", path)
    groups = {}
    for key, kind in (("zones", "zone"), ("lines", "line")):
        items = data.get(key, [])
        if not isinstance(items, list):
            raise InputError(f"'{key}' must be a list", path)
        groups[key] = tuple(_shape(item, kind, i, path) for i, item in enumerate(items))
    shapes = groups["zones"] + groups["lines"]
    if not shapes:
        raise InputError("the file has no zone and no line", path)
    names = [s.name for s in shapes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"the name {twice[0]!r} is used twice", path)
    return ZoneFile(
        path,
        groups["zones"],
        groups["lines"],
        _positive(data, "hysteresis_m", DEFAULT_HYSTERESIS_M, path),
        _positive(data, "bridge_gap_s", DEFAULT_BRIDGE_GAP_S, path),
    )
