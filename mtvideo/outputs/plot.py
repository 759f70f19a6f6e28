"""The top-down plot of every trajectory of a video (``<stem>.bev.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mtvideo.camera import Camera
from mtvideo.io_utils import atomic_path
from mtvideo.outputs.bev import grid_step, view_extent
from mtvideo.outputs.colors import track_color_float


def plot_bev(
    path: Path,
    trajectories: dict[int, np.ndarray],
    camera: Camera,
    image_size: tuple[int, int],
    title: str = "",
) -> None:
    """Write a PNG with each track's BEV path (``trajectories[id]``: (N, 2) metres)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    extent = view_extent(camera, image_size)
    pts = [p[np.isfinite(p).all(axis=1)] for p in trajectories.values()]
    pts = [p for p in pts if len(p)]
    xmin, xmax, ymin, ymax = extent.xmin, extent.xmax, extent.ymin, extent.ymax
    if pts:  # never cut a trajectory off
        allp = np.vstack(pts)
        xmin, ymin = min(xmin, allp[:, 0].min() - 1), min(ymin, allp[:, 1].min() - 1)
        xmax, ymax = max(xmax, allp[:, 0].max() + 1), max(ymax, allp[:, 1].max() + 1)
    fig, ax = plt.subplots(figsize=(7, 7), dpi=120)
    try:
        ax.fill(extent.fov_polygon[:, 0], extent.fov_polygon[:, 1], color="#e8e4c8",
                zorder=0, label="field of view")  # fmt: skip
        for corner in extent.far_corners:
            ax.plot(*np.c_[extent.camera_xy, corner], color="#b0a870", linewidth=0.8, zorder=1)
        ax.plot(*extent.camera_xy, marker="^", color="black", markersize=10, zorder=3,
                linestyle="none", label="camera")  # fmt: skip
        for tid, traj in sorted(trajectories.items()):
            ok = np.isfinite(traj).all(axis=1)
            if ok.sum() == 0:
                continue
            color = track_color_float(tid)
            t = traj[ok]
            ax.plot(t[:, 0], t[:, 1], "-", color=color, linewidth=1.4, zorder=2)
            ax.plot(t[-1, 0], t[-1, 1], "o", color=color, markersize=4, zorder=2)
            ax.annotate(str(tid), t[-1], textcoords="offset points", xytext=(3, 3), fontsize=7)
        step = grid_step(max(xmax - xmin, ymax - ymin))
        ax.set_xticks(np.arange(np.floor(xmin / step) * step, xmax + step, step))
        ax.set_yticks(np.arange(np.floor(ymin / step) * step, ymax + step, step))
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal")
        ax.grid(True, color="#cccccc", linewidth=0.6)
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        ax.set_title(title or "trajectories (bird's-eye view)")
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
