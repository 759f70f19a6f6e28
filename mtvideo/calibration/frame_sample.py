"""Which frames a calibration on a budget of frames reads (``mtvideo calibrate --frames``).

``process`` feeds the self-calibration every analysed frame. ``calibrate`` runs the pose network
on at most ``--frames`` of them, and frames spread evenly over a long video are seconds apart: too
far for the tracks to link, so the walkers lose their walking direction and every sighting counts
as a person of its own (``benchmarks/calibration_streaming.py``). So the budget is spent in bursts
of :data:`BURST` frames about :data:`~mtvideo.calibration.observations.RUN_SPACING_S` apart,
spread over the video; a clip short enough for an even stride within that spacing gets one.
"""

from __future__ import annotations

import math

import numpy as np

from mtvideo.calibration.observations import RUN_SPACING_S

#: frames of one burst: 10 frames 0.5 s apart follow each walker for 4.5 s
BURST = 10


def sample_indices(n: int, budget: int, fps: float) -> np.ndarray:
    """Indices (sorted, at most ``budget``) of the frames to read out of ``n`` consecutive ones
    at ``fps``."""
    if n <= budget:
        return np.arange(n)
    stride = math.ceil(n / budget)
    gap = max(1, int(RUN_SPACING_S * fps + 1e-9))
    if stride <= gap:
        return np.arange(0, n, stride)[:budget]
    length = min(BURST, budget)
    bursts = max(1, budget // length)
    span = (length - 1) * gap + 1
    starts = np.linspace(0, n - span, bursts).round().astype(np.int64)
    out = (starts[:, None] + gap * np.arange(length)[None, :]).ravel()
    return np.unique(out)[:budget]
