"""H.264 MP4 writer (PyAV + libx264).

yuv420p with ``+faststart`` is what browsers and ordinary players accept. yuv420p needs even
dimensions, so a frame with an odd width or height is padded by replicating its last column or row
(a 641×479 input gives a 642×480 MP4 whose extra column and row repeat the picture's edge; pixel
coordinates are unchanged, and nothing of the picture is cut). Frames keep the timestamps they are
given, so a variable-frame-rate input gives an MP4 of the same timing and length. The file is
written under a temporary name and renamed when closed without error.
"""

from __future__ import annotations

import contextlib
import math
from fractions import Fraction
from pathlib import Path
from types import TracebackType

import av
import numpy as np

from mtvideo.errors import InputError
from mtvideo.io_utils import PendingFile


def _rate(fps: float) -> Fraction:
    """A rational frame rate: 29.97 becomes 30000/1001, 7 stays 7."""
    for den in (1, 1001, 100, 1000):
        num = fps * den
        if abs(num - round(num)) < 1e-6 * den:
            return Fraction(round(num), den)
    return Fraction(fps).limit_denominator(100_000)


def _time_base(rate: Fraction) -> Fraction:
    """About 1/90000 s (MPEG's clock) and a whole number of ticks per frame at ``rate``, so
    constant-rate timestamps stay exact and variable ones are kept to 11 µs."""
    return Fraction(1, rate.numerator * max(1, math.ceil(90_000 / rate.numerator)))


class VideoWriter:
    """Write RGB frames to an H.264 MP4.

    Args:
        path: destination ``.mp4``.
        fps: frame rate (float; kept exact as a fraction): the nominal rate, and the spacing of
            frames written without a time.
        size: (width, height) of the frames that will be written; an odd width or height is
            padded to even by replicating the edge (see the module docstring).
        crf: x264 quality (lower is better; 18 is visually lossless, 23 the default).
        preset: x264 speed/size trade-off.
    """

    def __init__(
        self,
        path: str | Path,
        fps: float,
        size: tuple[int, int],
        crf: int = 20,
        preset: str = "veryfast",
    ) -> None:
        self.path = Path(path)
        width, height = int(size[0]), int(size[1])
        if width <= 0 or height <= 0:
            raise ValueError(f"invalid frame size {size}")
        if not fps > 0:
            raise ValueError(f"invalid fps {fps}")
        self.size = (width, height)
        self._enc_size = (width + width % 2, height + height % 2)
        if not self.path.parent.is_dir():
            raise InputError("output folder does not exist", self.path.parent)
        try:
            self._file = PendingFile(self.path, ".mp4")
        except OSError as exc:
            raise InputError(f"cannot write here ({exc.strerror})", self.path.parent) from None
        self._tmp = self._file.temp
        self._container = av.open(
            str(self._tmp), mode="w", format="mp4", options={"movflags": "+faststart"}
        )
        rate = _rate(fps)
        self._stream = self._container.add_stream("libx264", rate=rate)
        self._stream.width, self._stream.height = self._enc_size
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": preset}
        self._time_base = _time_base(rate)
        self._stream.codec_context.time_base = self._time_base
        self._ticks_per_frame = round(1 / (rate * self._time_base))
        self._t0: float | None = None
        self._last_pts = -1
        self.frames_written = 0
        self._closed = False

    def _pts(self, time_s: float | None) -> int:
        """The frame's timestamp in ticks: its time from the first frame's (the MP4 starts at 0),
        or one frame after the last without a time; always after the previous frame."""
        following = self._last_pts + self._ticks_per_frame if self._last_pts >= 0 else 0
        if time_s is None or not math.isfinite(time_s):
            return following
        if self._t0 is None:  # the first timed frame lands where an untimed one would
            self._t0 = float(time_s) - following * self._time_base
        pts = round((float(time_s) - self._t0) / self._time_base)
        return max(pts, self._last_pts + 1)

    def write(self, image: np.ndarray, time_s: float | None = None) -> None:
        """Append one (H, W, 3) uint8 RGB frame of the writer's size, shown at ``time_s``
        seconds (the input frame's time: a variable rate is kept) or, without it, one frame
        after the previous one."""
        if image.shape[:2] != (self.size[1], self.size[0]) or image.ndim != 3:
            raise ValueError(
                f"frame of shape {image.shape} does not match the writer size {self.size}"
            )
        pad_w = self._enc_size[0] - self.size[0]
        pad_h = self._enc_size[1] - self.size[1]
        if pad_w or pad_h:
            image = np.pad(image, ((0, pad_h), (0, pad_w), (0, 0)), mode="edge")
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image, np.uint8), format="rgb24")
        frame.pts = self._last_pts = self._pts(time_s)
        frame.time_base = self._time_base
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames_written += 1

    def close(self) -> None:
        """Flush the encoder and move the finished file into place."""
        self.finish()
        self.commit()

    def finish(self) -> None:
        """Flush the encoder and close the temporary file, without moving it into place yet
        (an output set renames all its files together, see :mod:`mtvideo.pipeline.outputs`)."""
        if self._closed:
            return
        self._closed = True
        try:
            for packet in self._stream.encode(None):
                self._container.mux(packet)
        finally:
            self._container.close()

    @property
    def temp_path(self) -> Path:
        """Where the file is written until :meth:`commit`."""
        return self._tmp

    def commit(self) -> None:
        """Move the finished file into place."""
        self._file.commit()

    def abort(self) -> None:
        """Discard the partial or finished-but-uncommitted file (used when the work that feeds
        the writer, or another output of the same set, fails)."""
        if not self._closed:
            self._closed = True
            with contextlib.suppress(Exception):
                self._container.close()
        self._file.discard()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
