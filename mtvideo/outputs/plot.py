"""The top-down plot of every trajectory of a video (``<stem>.bev.png``)."""

from __future__ import annotations

import contextlib
import functools
import logging
import warnings
from collections.abc import Iterator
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
        ax.fill(
            extent.fov_polygon[:, 0],
            extent.fov_polygon[:, 1],
            color="#e8e4c8",
            zorder=0,
            label="field of view",
        )
        for corner in extent.far_corners:
            ax.plot(*np.c_[extent.camera_xy, corner], color="#b0a870", linewidth=0.8, zorder=1)
        ax.plot(
            *extent.camera_xy,
            marker="^",
            color="black",
            markersize=10,
            zorder=3,
            linestyle="none",
            label="camera",
        )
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
        text, families = title_font(title or "trajectories (bird's-eye view)")
        ax.set_title(text, family=families, parse_math=False)  # a "$" in a name is text
        ax.legend(loc="upper right", fontsize=8)
        with warnings.catch_warnings():  # title_font leaves no glyph missing; this is a backstop
            warnings.filterwarnings(
                "ignore", message=r"Glyph \d+ .*missing from", category=UserWarning
            )
            fig.tight_layout()
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)


@functools.cache
def _charmap(font_file: str) -> frozenset[int]:
    from matplotlib.ft2font import FT2Font

    try:
        return frozenset(FT2Font(font_file).get_charmap())
    except (OSError, RuntimeError, ValueError):
        return frozenset()


def title_font(text: str) -> tuple[str, list[str]]:
    """The title and font families to draw it with, every character shown.

    A file name in a script the default font lacks (CJK, for one) takes an installed font that
    has the glyphs as fallback; characters no installed font has are written as ``\\uXXXX``
    escapes, so the name stays readable and matplotlib has no glyph to warn about.
    """
    from matplotlib import font_manager, rcParams

    default = font_manager.findfont(font_manager.FontProperties(family=rcParams["font.family"]))
    families = [font_manager.FontProperties(fname=default).get_name()]
    covered = set(_charmap(default))
    missing = {ord(c) for c in text if not c.isspace()} - covered
    names = sorted({f.name for f in font_manager.fontManager.ttflist} - {families[0]})
    for name in names:
        if not missing:
            break
        if name.startswith("Last Resort"):  # a box per character: the name would be lost
            continue
        try:  # the file matplotlib will take for this family in the title's style
            with _quiet_font_manager():  # probing logs "findfont: Failed to find font weight"
                font_file = font_manager.findfont(
                    font_manager.FontProperties(family=name), fallback_to_default=False
                )
        except ValueError:
            continue
        chars = _charmap(font_file)
        if missing & chars:
            families.append(name)
            covered |= chars
            missing -= chars
    shown = "".join(c if c.isspace() or ord(c) in covered else _escape(c) for c in text)
    return shown, families


@contextlib.contextmanager
def _quiet_font_manager() -> Iterator[None]:
    """matplotlib's font manager without its warnings: the families probed for a title are
    not the user's concern, and a missing one is simply not taken."""
    logger = logging.getLogger("matplotlib.font_manager")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _escape(char: str) -> str:
    code = ord(char)
    return f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"
