"""Small inline SVG figures: axes, lines, bars and shapes, written as text.

A figure maps data coordinates to an SVG view box; :class:`Axes` holds that mapping so the
figures (:mod:`mtvideo.report.figures`) only say what to draw.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from html import escape

import numpy as np

PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def colour(k: int) -> str:
    return PALETTE[k % len(PALETTE)]


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """About ``count`` round tick values covering [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo]
    raw = (hi - lo) / count
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    first = math.ceil(lo / step) * step
    return [round(first + k * step, 10) for k in range(int((hi - first) / step + 1e-9) + 1)]


@dataclass
class Axes:
    """A plot area of ``width``×``height`` pixels for the data box ``x``×``y``."""

    x: tuple[float, float]
    y: tuple[float, float]
    width: int = 480
    height: int = 300
    margin: tuple[int, int, int, int] = (12, 12, 36, 48)  # top, right, bottom, left
    equal: bool = False
    parts: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        (x0, x1), (y0, y1) = self.x, self.y
        if x1 <= x0:
            x0, x1 = x0 - 1, x1 + 1
        if y1 <= y0:
            y0, y1 = y0 - 1, y1 + 1
        top, right, bottom, left = self.margin
        w, h = self.width - left - right, self.height - top - bottom
        if self.equal:  # one metre the same length on both axes
            scale = min(w / (x1 - x0), h / (y1 - y0))
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            x0, x1 = cx - w / scale / 2, cx + w / scale / 2
            y0, y1 = cy - h / scale / 2, cy + h / scale / 2
        self.x, self.y = (x0, x1), (y0, y1)

    def px(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        top, right, bottom, left = self.margin
        w, h = self.width - left - right, self.height - top - bottom
        u = left + (np.asarray(x, float) - self.x[0]) / (self.x[1] - self.x[0]) * w
        v = top + h - (np.asarray(y, float) - self.y[0]) / (self.y[1] - self.y[0]) * h
        return u, v

    def frame(self, xlabel: str, ylabel: str) -> None:
        """The box, ticks, grid and axis labels."""
        top, right, bottom, left = self.margin
        for t in nice_ticks(*self.x):
            u, _ = self.px(t, self.y[0])
            self.parts.append(
                f'<line x1="{u:.1f}" y1="{top}" x2="{u:.1f}" y2="{self.height - bottom}" '
                f'class="grid"/><text x="{u:.1f}" y="{self.height - bottom + 14}" '
                f'text-anchor="middle">{t:g}</text>'
            )
        for t in nice_ticks(*self.y):
            _, v = self.px(self.x[0], t)
            self.parts.append(
                f'<line x1="{left}" y1="{v:.1f}" x2="{self.width - right}" y2="{v:.1f}" '
                f'class="grid"/><text x="{left - 4}" y="{v + 4:.1f}" '
                f'text-anchor="end">{t:g}</text>'
            )
        self.parts.append(
            f'<rect x="{left}" y="{top}" width="{self.width - left - right}" '
            f'height="{self.height - top - bottom}" class="box"/>'
            f'<text x="{(left + self.width - right) / 2:.0f}" y="{self.height - 4}" '
            f'text-anchor="middle">{escape(xlabel)}</text>'
            f'<text transform="translate(12 {(top + self.height - bottom) / 2:.0f}) '
            f'rotate(-90)" text-anchor="middle">{escape(ylabel)}</text>'
        )

    def polyline(self, x, y, stroke: str, width: float = 1.5, extra: str = "") -> None:
        u, v = self.px(x, y)
        ok = np.isfinite(u) & np.isfinite(v)
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(u[ok], v[ok], strict=True))
        if pts:
            self.parts.append(
                f'<polyline points="{pts}" fill="none" stroke="{stroke}" '
                f'stroke-width="{width}" {extra}/>'
            )

    def polygon(self, x, y, stroke: str, fill: str) -> None:
        u, v = self.px(x, y)
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(u, v, strict=True))
        self.parts.append(
            f'<polygon points="{pts}" fill="{fill}" stroke="{stroke}" stroke-width="2"/>'
        )

    def bars(self, left: np.ndarray, right: np.ndarray, heights: np.ndarray, fill: str) -> None:
        for a, b, h in zip(left, right, heights, strict=True):
            u0, v0 = self.px(a, h)
            u1, v1 = self.px(b, 0.0)
            self.parts.append(
                f'<rect x="{u0:.1f}" y="{v0:.1f}" width="{max(u1 - u0 - 1, 0.5):.1f}" '
                f'height="{max(v1 - v0, 0):.1f}" fill="{fill}"><title>{a:g}–{b:g}: '
                f"{h:g}</title></rect>"
            )

    def dot(self, x: float, y: float, fill: str, radius: float = 4.0) -> None:
        u, v = self.px(x, y)
        self.parts.append(
            f'<circle cx="{float(u):.1f}" cy="{float(v):.1f}" r="{radius}" fill="{fill}"/>'
        )

    def text(self, x: float, y: float, label: str, fill: str = "#222") -> None:
        u, v = self.px(x, y)
        self.parts.append(
            f'<text x="{float(u) + 4:.1f}" y="{float(v) - 4:.1f}" fill="{fill}">'
            f"{escape(label)}</text>"
        )

    def svg(self, title: str) -> str:
        return svg_document(self.width, self.height, title, self.parts)


def svg_document(width: int, height: int, title: str, parts: Iterable[str]) -> str:
    """An inline ``<svg>`` element with a title for screen readers."""
    return (
        f'<svg viewBox="0 0 {width} {height}" '
        f'width="{width}" height="{height}" role="img"><title>{escape(title)}</title>'
        + "".join(parts)
        + "</svg>"
    )
