"""Track colours, identical in the annotated video and the BEV plot."""

from __future__ import annotations

# A 20-colour qualitative palette (RGB), bright enough on video.
_PALETTE = (
    (230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48),
    (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212),
    (0, 128, 128), (220, 190, 255), (170, 110, 40), (255, 250, 200), (128, 0, 0),
    (170, 255, 195), (128, 128, 0), (255, 215, 180), (0, 0, 128), (255, 255, 255),
)  # fmt: skip


def track_color(track_id: int) -> tuple[int, int, int]:
    """RGB colour of a track, stable across runs."""
    return _PALETTE[(int(track_id) * 7) % len(_PALETTE)]


def track_color_float(track_id: int) -> tuple[float, float, float]:
    r, g, b = track_color(track_id)
    return (r / 255, g / 255, b / 255)
