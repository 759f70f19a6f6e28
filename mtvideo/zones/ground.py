"""Zones on the ground: pixel shapes mapped to metres through the run's camera.

A shape drawn in pixels is a shape on the ground seen through the lens: each edge is divided
into steps of at most :data:`EDGE_STEP_PX` pixels before its points are mapped, so an edge that
is straight in the image follows the ground curve the lens makes of it. A pixel that is outside
the image, above the horizon, or so close to it that it lands more than
:data:`MAX_RANGE_M` away, is refused with one line naming the shape.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from mtvideo.errors import InputError
from mtvideo.zones.model import Shape, ZoneFile, check_shape, read_zones

if TYPE_CHECKING:
    from pathlib import Path

    from mtvideo.camera import Camera

#: longest pixel step of a mapped edge
EDGE_STEP_PX = 8.0
#: a ground point further than this from the camera's foot point is too near the horizon to use
MAX_RANGE_M = 500.0


@dataclass(frozen=True)
class GroundZones:
    """Every shape of a zones file in the output's ground frame (metres)."""

    source: ZoneFile
    zones: tuple[Shape, ...]
    lines: tuple[Shape, ...]

    @property
    def shapes(self) -> tuple[Shape, ...]:
        return self.zones + self.lines


def check_in_image(shape: Shape, size: tuple[int, int], zones: ZoneFile) -> None:
    """Refuse a pixel shape with a point outside the ``size`` (width, height) image."""
    w, h = size
    pts = shape.points
    out = (pts[:, 0] < 0) | (pts[:, 0] > w) | (pts[:, 1] < 0) | (pts[:, 1] > h)
    if out.any():
        k = int(np.flatnonzero(out)[0])
        u, v = pts[k]
        raise InputError(
            f"{shape.label}: point {k + 1} ({u:g}, {v:g}) is outside the {w}×{h} image",
            zones.path,
        )


def _dense(points: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Points along the edges, at most :data:`EDGE_STEP_PX` apart, and which of them are the
    shape's own vertices."""
    ends = np.roll(points, -1, axis=0) if closed else points[1:]
    starts = points if closed else points[:-1]
    out, vertex = [], []
    for a, b in zip(starts, ends, strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / EDGE_STEP_PX)))
        f = np.arange(n)[:, None] / n
        out.append(a + f * (b - a))
        vertex.extend([True] + [False] * (n - 1))
    if not closed:
        out.append(points[-1:])
        vertex.append(True)
    return np.concatenate(out), np.asarray(vertex)


def to_ground(shape: Shape, camera: Camera, zones: ZoneFile) -> Shape:
    """One pixel shape on the ground (a metre shape is returned as it is)."""
    if shape.units == "m":
        return shape
    dense, vertex = _dense(shape.points, shape.closed)
    xy, hit = camera.ground_point(dense)
    far = ~hit | ~(np.linalg.norm(xy - camera.center_world[:2], axis=1) <= MAX_RANGE_M)
    if far.any():
        k = int(np.flatnonzero(far)[0])
        u, v = dense[k]
        where = f"point {int(np.sum(vertex[: k + 1]))}" if vertex[k] else "an edge"
        problem = "above the horizon" if not hit[k] else f"over {MAX_RANGE_M:g} m away"
        raise InputError(
            f"{shape.label}: {where} (pixel {u:.0f}, {v:.0f}) is not on the ground: it is "
            f"{problem} for this camera",
            zones.path,
        )
    mapped = replace(shape, units="m", points=xy)
    check_shape(mapped, zones.path)
    return mapped


def ground_zones(
    zones: ZoneFile, camera: Camera | None, size: tuple[int, int] | None
) -> GroundZones:
    """Every shape in metres. Pixel shapes are checked against the image ``size`` first (when
    it is known); with
    ``camera`` None only that check is made (a camera file is known before the models load, a
    self-calibrated camera only after its pass) and the pixel shapes are returned unmapped."""
    for shape in zones.shapes:
        if shape.units == "px" and size is not None:
            check_in_image(shape, size, zones)
    if camera is None:
        return GroundZones(zones, zones.zones, zones.lines)
    return GroundZones(
        zones,
        tuple(to_ground(s, camera, zones) for s in zones.zones),
        tuple(to_ground(s, camera, zones) for s in zones.lines),
    )


def run_zones(
    zones_file: Path | None, camera: Camera | None, size: tuple[int, int]
) -> GroundZones | None:
    """The zones of a ``process`` run (``--zones``) on the ground, None without a file; see
    :func:`ground_zones` for ``camera`` None."""
    if zones_file is None:
        return None
    return ground_zones(read_zones(zones_file), camera, size)
