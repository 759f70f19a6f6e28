"""Plane geometry of the zones' shapes: segment intersection, signed distances, simplicity.

One function per concept, shared by the file checks (:mod:`mtvideo.zones.model`), the ground
mapping and the counting, so a shape is judged the same way everywhere.
"""

from __future__ import annotations

import itertools

import numpy as np

#: lengths below this (metres or pixels) count as zero
EPS = 1e-9


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segments_intersect(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """Whether the closed segments p1–p2 and q1–q2 share a point (touching counts)."""
    d1, d2 = p2 - p1, q2 - q1
    o1, o2 = _cross(d1, q1 - p1), _cross(d1, q2 - p1)
    o3, o4 = _cross(d2, p1 - q1), _cross(d2, p2 - q1)
    if ((o1 > EPS and o2 < -EPS) or (o1 < -EPS and o2 > EPS)) and (
        (o3 > EPS and o4 < -EPS) or (o3 < -EPS and o4 > EPS)
    ):
        return True

    def on(a: np.ndarray, b: np.ndarray, c: np.ndarray, o: float) -> bool:
        return (
            abs(o) <= EPS
            and bool(np.all(np.minimum(a, b) - EPS <= c))
            and bool(np.all(c <= np.maximum(a, b) + EPS))
        )

    return on(p1, p2, q1, o1) or on(p1, p2, q2, o2) or on(q1, q2, p1, o3) or on(q1, q2, p2, o4)


def first_self_intersection(points: np.ndarray, closed: bool) -> tuple[int, int] | None:
    """The first pair of edges (by index) of a polyline, or of a polygon when ``closed``, that
    meet other than at the vertex two neighbouring edges share; None for a simple shape."""
    pts = np.asarray(points, np.float64)
    ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
    starts = pts if closed else pts[:-1]
    n = len(starts)
    for i in range(n):
        for j in range(i + 1, n):
            neighbours = j == i + 1 or (closed and i == 0 and j == n - 1)
            if neighbours:
                continue
            if segments_intersect(starts[i], ends[i], starts[j], ends[j]):
                return i, j
    return None


def polygon_area(points: np.ndarray) -> float:
    """Signed area (positive counter-clockwise, shoelace formula)."""
    p = np.asarray(points, np.float64)
    return 0.5 * float(np.sum(_cross(p, np.roll(p, -1, axis=0))))


def _closest_on_segments(
    xy: np.ndarray, starts: np.ndarray, ends: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For points (N, 2) and segments (M, 2): distance to each segment (N, M), the parameter of
    the closest point along it (N, M, clipped to [0, 1]) and the cross product that gives the
    side (N, M, positive on the segment's left)."""
    d = ends - starts
    length2 = np.maximum(np.sum(d * d, axis=1), EPS)
    rel = xy[:, None, :] - starts[None, :, :]
    t = np.clip(np.sum(rel * d[None], axis=2) / length2[None], 0.0, 1.0)
    closest = starts[None] + t[..., None] * d[None]
    dist = np.linalg.norm(xy[:, None, :] - closest, axis=2)
    return dist, t, _cross(d[None], rel)


def polygon_signed_distance(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (N,) of points to a simple polygon's boundary, positive inside, negative
    outside (even-odd rule for the inside)."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    starts = np.asarray(polygon, np.float64)
    ends = np.roll(starts, -1, axis=0)
    dist, _, _ = _closest_on_segments(xy, starts, ends)
    x, y = xy[:, :1], xy[:, 1:]
    ay, by = starts[None, :, 1], ends[None, :, 1]
    straddle = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cut = starts[None, :, 0] + (y - ay) * (ends[None, :, 0] - starts[None, :, 0]) / (by - ay)
    inside = np.sum(straddle & (x < x_cut), axis=1) % 2 == 1
    return np.where(inside, 1.0, -1.0) * dist.min(axis=1)


def line_signed_distance(xy: np.ndarray, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (N,) of points to a polyline, positive on its left seen from above when
    walking from its first point to its last, and whether each point lies within the line's
    ends (its closest point is not one of the two end points, approached from beyond)."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    pts = np.asarray(line, np.float64)
    dist, t, side = _closest_on_segments(xy, pts[:-1], pts[1:])
    k = np.argmin(dist, axis=1)
    rows = np.arange(len(xy))
    beyond_start = (k == 0) & (t[rows, k] <= 0.0)
    beyond_end = (k == len(pts) - 2) & (t[rows, k] >= 1.0)
    sign = np.where(side[rows, k] >= 0, 1.0, -1.0)
    return sign * dist[rows, k], ~(beyond_start | beyond_end)


def path_meets_polyline(path: np.ndarray, line: np.ndarray) -> bool:
    """Whether a path (K, 2) touches a polyline (L, 2) anywhere between the line's ends."""
    for a, b in itertools.pairwise(path):
        for c, d in itertools.pairwise(line):
            if segments_intersect(a, b, c, d):
                return True
    return False
