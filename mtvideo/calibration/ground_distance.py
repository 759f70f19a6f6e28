"""A known length on the ground (``--ground-distance U1,V1,U2,V2,METRES``) as the scale of a
self-calibration.

The people fix the camera's angles and focal length well, its scale only through the assumed
stature (a crowd's mean is uncertain by a few per cent). Two image points on the ground whose
distance the user knows (a lane width, a paving grid) fix the scale instead: the camera height
is multiplied by the ratio of the known distance to the distance between the two points'
ground positions under the estimated camera, which leaves its angles as they were.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mtvideo.errors import InputError

OPTION = "--ground-distance"


@dataclass(frozen=True)
class GroundDistance:
    """Two ground points in pixels and their distance in metres."""

    u1: float
    v1: float
    u2: float
    v2: float
    metres: float

    @property
    def pixels(self) -> np.ndarray:
        """(2, 2) the two points' pixels."""
        return np.array([[self.u1, self.v1], [self.u2, self.v2]], dtype=np.float64)

    def text(self) -> str:
        """The option's value as the user writes it."""
        return f"{self.u1:g},{self.v1:g},{self.u2:g},{self.v2:g},{self.metres:g}"


def parse_ground_distance(value: str) -> GroundDistance:
    """``U1,V1,U2,V2,METRES`` → :class:`GroundDistance`; a bad value is one line naming the
    option."""
    parts = [p.strip() for p in str(value).split(",")]
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        numbers = []
    if len(numbers) != 5 or not all(math.isfinite(x) for x in numbers):
        raise InputError(f"{OPTION} takes U1,V1,U2,V2,METRES (five numbers), got {value!r}")
    gd = GroundDistance(*numbers)
    if gd.metres <= 0:
        raise InputError(f"{OPTION}: the distance must be > 0 metres, got {gd.metres:g}")
    if math.hypot(gd.u2 - gd.u1, gd.v2 - gd.v1) < 1.0:
        raise InputError(f"{OPTION}: the two points are the same pixel")
    return gd


def check_inside(gd: GroundDistance, image_size: tuple[int, int]) -> None:
    """Refuse points outside the image, in one line."""
    w, h = image_size
    for k, (u, v) in enumerate(gd.pixels, start=1):
        if not (0 <= u < w and 0 <= v < h):
            raise InputError(f"{OPTION}: point {k} ({u:g}, {v:g}) lies outside the {w}×{h} image")


def ground_span(camera, gd: GroundDistance) -> float:
    """The two points' distance on the ground under ``camera`` (metres); refuses a point at or
    above the horizon, in one line."""
    xy, hit = camera.ground_point(gd.pixels)
    for k, ok in enumerate(np.atleast_1d(hit), start=1):
        if not ok:
            u, v = gd.pixels[k - 1]
            raise InputError(
                f"{OPTION}: point {k} ({u:g}, {v:g}) lies at or above the horizon of the "
                "estimated camera, not on the ground"
            )
    return float(np.linalg.norm(xy[1] - xy[0]))


def _camera_of(q: dict, image_size: tuple[int, int]):
    """The simple-pose camera (with its lens) of one fit's quantities."""
    from dataclasses import replace

    from mtvideo.calibration.geometry import simple_camera

    cam = simple_camera(
        q["focal_px"], q["height_m"], q["pitch_deg"], q["roll_deg"], image_size, "anchor"
    )
    k1 = q.get("k1") or 0.0
    return replace(cam, dist=np.array([k1, 0.0, 0.0, 0.0, 0.0])) if k1 else cam


def anchor(
    est: dict, reps: list[dict], image_size: tuple[int, int], gd: GroundDistance
) -> tuple[dict, list[dict], dict]:
    """The estimate and its replicates with the height scaled so that the two points lie
    ``gd.metres`` apart on the ground (each replicate by its own camera's ratio), and what was
    done, for the description."""
    check_inside(gd, image_size)

    def scaled(q: dict) -> dict:
        span = ground_span(_camera_of(q, image_size), gd)
        return {**q, "height_m": q["height_m"] * gd.metres / span}

    anchored = scaled(est)
    out = []
    for q in reps:
        try:
            out.append(scaled(q))
        except InputError:  # a replicate whose horizon passes below a point: no scale
            continue
    info = {
        "ground_distance": {
            "points_px": gd.pixels.tolist(),
            "metres": gd.metres,
            "scale": round(anchored["height_m"] / est["height_m"], 5),
        }
    }
    return anchored, out, info
