"""The decoded frame container."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Frame:
    """One decoded frame.

    Attributes:
        index: 0-based decode index in the file (counting every decoded frame, also those
            skipped by ``start_s``), the ``frame`` column of every output.
        time_s: presentation time in seconds from the start of the stream; with an ``fps``
            override it is ``index / fps``.
        image: (H, W, 3) uint8 RGB, upright (rotation metadata applied).
    """

    index: int
    time_s: float
    image: np.ndarray

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])
