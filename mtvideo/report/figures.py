"""The report's figures: the frame with the trajectories, the BEV with the zones, people
present over time and the speed histogram, each an inline SVG string."""

from __future__ import annotations

import base64
from html import escape

import numpy as np
import pandas as pd

from mtvideo.camera import Camera
from mtvideo.report.svg import Axes, colour, svg_document
from mtvideo.zones.ground import GroundZones

#: the frame is shown at most this wide (pixels), to keep the report small
FRAME_WIDTH = 560
ZONE_FILL = "rgba(255, 200, 0, 0.25)"
LINE_COLOUR = "#d62728"


def png_data_uri(rgb: np.ndarray) -> str:
    """An RGB image as a ``data:image/png`` URI."""
    import cv2

    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def _pixel_shapes(ground: GroundZones | None, camera: Camera) -> list[tuple[str, bool, np.ndarray]]:
    """(name, closed, pixel points) of every shape: pixel shapes as given, metre shapes
    projected through the camera."""
    if ground is None:
        return []
    out = []
    for shape in ground.source.shapes:
        pts = shape.points
        if shape.units == "m":
            pts, front = camera.project(np.c_[pts, np.zeros(len(pts))])
            if not front.all():
                continue
        out.append((shape.name, shape.closed, pts))
    return out


def frame_figure(
    rgb: np.ndarray, rows: pd.DataFrame, ground: GroundZones | None, camera: Camera
) -> str:
    """The frame, scaled to :data:`FRAME_WIDTH`, with each track's foot path (the bottom
    centre of its box) and the zones and lines drawn on it."""
    import cv2

    h, w = rgb.shape[:2]
    scale = min(1.0, FRAME_WIDTH / w)
    small = cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
    W, H = small.shape[1], small.shape[0]
    parts = [f'<image href="{png_data_uri(small)}" x="0" y="0" width="{W}" height="{H}"/>']
    for name, closed, pts in _pixel_shapes(ground, camera):
        p = " ".join(f"{u * scale:.1f},{v * scale:.1f}" for u, v in pts)
        if closed:
            parts.append(f'<polygon points="{p}" fill="{ZONE_FILL}" stroke="#ffc800"/>')
        else:
            parts.append(
                f'<polyline points="{p}" fill="none" stroke="{LINE_COLOUR}" stroke-width="3"/>'
            )
        u, v = pts[0] * scale
        parts.append(f'<text x="{u + 4:.0f}" y="{v - 4:.0f}" class="onimg">{escape(name)}</text>')
    for k, (_, track) in enumerate(rows.groupby("track_id")):
        u = (track["x1"] + track["x2"]).to_numpy() / 2 * scale
        v = track["y2"].to_numpy() * scale
        p = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(u, v, strict=True))
        parts.append(f'<polyline points="{p}" fill="none" stroke="{colour(k)}" stroke-width="2"/>')
    return svg_document(W, H, "frame with the trajectories", parts)


def bev_figure(rows: pd.DataFrame, ground: GroundZones | None, camera: Camera) -> str:
    """Every trajectory from above, with the zones, the lines (arrow to the positive side)
    and the camera's foot point."""
    xy = rows[["bev_x_m", "bev_y_m"]].to_numpy(np.float64)
    shapes = [] if ground is None else [s.points for s in ground.shapes]
    cam = np.asarray(camera.center_world[:2], np.float64)[None]
    every = np.concatenate([xy[np.isfinite(xy).all(axis=1)], *shapes, cam])
    lo, hi = every.min(axis=0) - 1, every.max(axis=0) + 1
    ax = Axes((lo[0], hi[0]), (lo[1], hi[1]), width=520, height=420, equal=True)
    ax.frame("X (m)", "Y (m)")
    for shape in () if ground is None else ground.zones:
        ax.polygon(shape.points[:, 0], shape.points[:, 1], "#e0a800", ZONE_FILL)
        ax.text(*shape.points[0], shape.name)
    for shape in () if ground is None else ground.lines:
        p = shape.points
        ax.polyline(p[:, 0], p[:, 1], LINE_COLOUR, 3)
        mid = (p[0] + p[-1]) / 2
        d = p[-1] - p[0]
        left = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
        arrow = np.stack([mid, mid + 1.5 * left])
        ax.polyline(arrow[:, 0], arrow[:, 1], LINE_COLOUR, 2)
        ax.text(*(mid + 1.5 * left), f"{shape.name} +")
    for k, (_, track) in enumerate(rows.groupby("track_id")):
        ax.polyline(track["bev_x_m"], track["bev_y_m"], colour(k), 1.5)
    ax.dot(float(cam[0, 0]), float(cam[0, 1]), "#000")
    ax.text(cam[0, 0], cam[0, 1], "camera")
    return ax.svg("bird's-eye view with the zones")


def presence_figure(rows: pd.DataFrame) -> str:
    """How many people the tool saw in each analysed frame, over time."""
    per = rows.groupby("time_s")["track_id"].nunique()
    t, n = per.index.to_numpy(np.float64), per.to_numpy(np.float64)
    ax = Axes(
        (float(t.min()) if len(t) else 0, float(t.max()) if len(t) else 1),
        (0, float(n.max()) + 1 if len(n) else 1),
    )
    ax.frame("time (s)", "people present")
    ax.polyline(t, n, colour(0), 2)
    return ax.svg("people present over time")


def speed_figure(speeds: np.ndarray, bin_mps: float = 0.25) -> str:
    """Histogram of the people's mean walking speeds."""
    s = speeds[np.isfinite(speeds)]
    top = max(2.0, float(s.max()) + bin_mps) if len(s) else 2.0
    edges = np.arange(0, top + bin_mps, bin_mps)
    counts, _ = np.histogram(s, edges)
    ax = Axes((0, float(edges[-1])), (0, float(counts.max()) + 1 if len(s) else 1))
    ax.frame("mean speed (m/s)", "people")
    ax.bars(edges[:-1], edges[1:], counts.astype(float), colour(0))
    return ax.svg("speed histogram")
