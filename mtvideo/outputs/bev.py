"""Bird's-eye-view geometry shared by the video inset and the BEV plot: what the camera sees."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.camera import Camera


@dataclass(frozen=True)
class ViewExtent:
    """Ground area to draw (world metres) and the camera's field-of-view outline on the ground."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    camera_xy: np.ndarray  # (2,)
    fov_polygon: np.ndarray  # (K, 2) ground outline of the image (cut at the maximum range)
    far_corners: np.ndarray  # (2, 2) far left and far right corners of that outline


def ground_footprint(camera: Camera, image_size: tuple[int, int], max_range_m: float = 40.0):
    """Ground outline of the image border, rays that miss the ground cut at ``max_range_m``."""
    w, h = image_size
    border = np.concatenate(
        [
            np.c_[np.linspace(0, w - 1, 25), np.full(25, h - 1)],  # bottom edge, left → right
            np.c_[np.full(15, w - 1), np.linspace(h - 1, 0, 15)],  # right edge, up
            np.c_[np.linspace(w - 1, 0, 25), np.zeros(25)],  # top edge, right → left
            np.c_[np.zeros(15), np.linspace(0, h - 1, 15)],  # left edge, down
        ]
    )
    rays = camera.pixel_ray_world(border)
    cxy = camera.center_world[:2]
    ground, hit = camera.meet_plane(rays)
    reach = np.where(hit, np.linalg.norm(np.nan_to_num(ground - cxy), axis=-1), np.inf)
    direction = rays[:, :2] / np.maximum(np.linalg.norm(rays[:, :2], axis=-1), 1e-9)[:, None]
    return cxy + direction * np.minimum(reach, max_range_m)[:, None]


def view_extent(
    camera: Camera, image_size: tuple[int, int], max_range_m: float = 40.0, margin_m: float = 2.0
) -> ViewExtent:
    """A square ground area holding the camera and what it sees up to ``max_range_m``."""
    foot = ground_footprint(camera, image_size, max_range_m)
    cxy = camera.center_world[:2].astype(float)
    allpts = np.vstack([foot, cxy])
    lo = allpts.min(axis=0) - margin_m
    hi = allpts.max(axis=0) + margin_m
    centre = (lo + hi) / 2
    half = float(max(hi - lo)) / 2
    return ViewExtent(
        xmin=centre[0] - half,
        xmax=centre[0] + half,
        ymin=centre[1] - half,
        ymax=centre[1] + half,
        camera_xy=cxy,
        fov_polygon=foot,
        far_corners=foot[[64, 39]],
    )


def grid_step(span_m: float) -> float:
    """A round grid spacing giving 4–10 lines over ``span_m``."""
    for step in (1, 2, 5, 10, 20, 50, 100, 200):
        if span_m / step <= 10:
            return float(step)
    return 500.0
