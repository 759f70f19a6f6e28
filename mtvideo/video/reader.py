"""Streaming video decoder.

Frames are decoded one at a time and handed on; nothing is buffered, so memory does not grow with
the length of the video.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType

import av

from mtvideo.errors import InputError
from mtvideo.video._av import check_readable, frame_rotation, open_error, upright
from mtvideo.video.frame import Frame
from mtvideo.video.probe import VideoInfo, probe_video

log = logging.getLogger(__name__)


def check_timing(
    fps: float | None = None, start_s: float | None = None, end_s: float | None = None
) -> None:
    """Refuse a frame-rate override or time window that cannot select frames (NaN, infinite,
    negative, or an end not after the start), naming the option; shared by the reader and the
    settings of ``process`` so a batch refuses it once instead of failing every video."""
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise InputError(f"--fps must be a positive number, got {fps}")
    for name, value in (("--start", start_s), ("--end", end_s)):
        if value is not None and not math.isfinite(value):
            raise InputError(f"{name} must be a finite number of seconds, got {value}")
    if start_s is not None and start_s < 0:
        raise InputError(f"--start must be >= 0, got {start_s}")
    if end_s is not None and end_s <= 0:
        raise InputError(f"--end must be > 0, got {end_s}")
    if start_s is not None and end_s is not None and end_s <= start_s:
        raise InputError(f"--end ({end_s}) must be after --start ({start_s})")


class VideoReader:
    """Iterate the frames of a video as :class:`Frame` objects (RGB, upright).

    Args:
        path: any file FFmpeg can read.
        fps: override the frame rate (for files whose header is wrong, e.g. the example clip,
            stored as 10 fps but captured at 7). Timestamps then become ``index / fps``.
        start_s, end_s: only yield frames whose time lies in ``[start_s, end_s)``. Frame indices
            stay those of the whole file.
        threads: let FFmpeg decode with frame/slice threads.
        strict: stop at the first undecodable frame (:class:`InputError`). Otherwise such
            frames are skipped (their indices stay unused), counted in :attr:`skipped_frames`
            and, with :attr:`warn_skipped`, reported in one warning at the end: a few corrupt
            packets should not lose the rest of the video.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        fps: float | None = None,
        start_s: float | None = None,
        end_s: float | None = None,
        threads: bool = True,
        strict: bool = False,
    ) -> None:
        self.path = Path(path)
        self.strict = strict
        self.skipped_frames = 0
        self.warn_skipped = True
        check_timing(fps, start_s, end_s)
        check_readable(self.path)
        self.info: VideoInfo = probe_video(self.path)
        self.fps_override = fps
        self.start_s = start_s
        self.end_s = end_s
        if start_s is not None and start_s >= self.duration_s:
            raise InputError(
                f"--start {start_s:g} s is beyond the end of the video ({self.duration_s:.2f} s)",
                self.path,
            )
        self._threads = threads
        self._container: av.container.InputContainer | None = None

    @property
    def fps(self) -> float:
        """The frame rate in use: the override if given, else the measured or stored one."""
        if self.fps_override is not None:
            return float(self.fps_override)
        return float(self.info.fps_measured or self.info.fps_stored)

    @property
    def duration_s(self) -> float:
        if self.fps_override is not None:
            return self.info.frame_count / self.fps_override
        return self.info.duration_s

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the yielded frames."""
        return self.info.display_size

    def expected_frames(self) -> int:
        """How many frames iteration will yield (exact for constant-rate files)."""
        start = 0 if self.start_s is None else math.ceil(self.start_s * self.fps - 1e-6)
        stop = self.info.frame_count
        if self.end_s is not None:
            stop = min(stop, math.ceil(self.end_s * self.fps - 1e-6))
        return max(0, stop - start)

    def __iter__(self) -> Iterator[Frame]:
        try:
            container = av.open(str(self.path), mode="r")
        except (av.FFmpegError, OSError) as exc:
            raise open_error(self.path, exc) from None
        self._container = container
        stream = container.streams.video[0]
        if self._threads:
            stream.thread_type = "AUTO"
        time_base = float(stream.time_base)
        t0 = None
        self.skipped_frames = 0
        try:
            for index, av_frame in self._decoded(container, stream):
                if self.fps_override is not None:
                    t = index / self.fps_override
                else:
                    pts = av_frame.pts if av_frame.pts is not None else av_frame.dts
                    if pts is None:
                        t = index / self.fps
                    else:
                        t0 = pts if t0 is None else t0
                        t = (pts - t0) * time_base
                if self.start_s is not None and t < self.start_s - 1e-9:
                    continue
                if self.end_s is not None and t >= self.end_s - 1e-9:
                    break
                image = upright(av_frame.to_ndarray(format="rgb24"), frame_rotation(av_frame))
                yield Frame(index=index, time_s=float(t), image=image)
        finally:
            container.close()
            self._container = None
        if self.skipped_frames and self.warn_skipped:
            log.warning(
                "%s: %d undecodable frame(s) skipped (--strict-decode stops at the first)",
                self.path,
                self.skipped_frames,
            )

    def _decoded(self, container, stream) -> Iterator[tuple[int, av.VideoFrame]]:
        """Each decoded frame with its index; a packet that does not decode takes one index."""
        index = -1
        for packet in container.demux(stream):
            try:
                frames = packet.decode()
            except av.FFmpegError as exc:
                if self.strict:
                    raise InputError(
                        f"decoding failed at frame {index + 1} ({exc})", self.path
                    ) from None
                index += 1
                self.skipped_frames += 1
                continue
            for av_frame in frames:
                index += 1
                yield index, av_frame

    def close(self) -> None:
        if self._container is not None:
            self._container.close()
            self._container = None

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def open_video(
    path: str | Path,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> VideoReader:
    """Open a video for streaming decode; see :class:`VideoReader`."""
    return VideoReader(path, fps=fps, start_s=start_s, end_s=end_s)
