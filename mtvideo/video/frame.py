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

    def __post_init__(self) -> None:
        image = self.image
        if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3:
            shape = getattr(image, "shape", type(image).__name__)
            raise ValueError(f"Frame: image must be (H, W, 3) RGB, got {shape}")
        if image.dtype != np.uint8:
            raise ValueError(f"Frame: image must be uint8, got {image.dtype}")
        if image.shape[0] == 0 or image.shape[1] == 0:
            raise ValueError(f"Frame: image is empty, {image.shape}")
        if isinstance(self.index, bool) or not isinstance(self.index, int | np.integer):
            raise ValueError(f"Frame: index must be an integer, got {self.index!r}")
        if self.index < 0:
            raise ValueError(f"Frame: index must be >= 0, got {self.index}")

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])
