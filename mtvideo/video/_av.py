"""Opening files with PyAV and turning FFmpeg's exceptions into one-line user errors."""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path

import av
import numpy as np

from mtvideo.errors import InputError

logging.getLogger("libav").setLevel(logging.CRITICAL)
av.logging.set_level(av.logging.PANIC)


def check_readable(path: Path) -> None:
    """Fail early, with a clear message, for the common non-video cases."""
    if not path.exists():
        raise InputError("no such file", path)
    if path.is_dir():
        raise InputError("is a folder, not a video file", path)
    if path.stat().st_size == 0:
        raise InputError("empty file (0 bytes)", path)


def _looks_like_a_container(path: Path) -> bool:
    """True when the file starts like an MP4/MOV, Matroska/WebM or AVI: if FFmpeg still cannot
    open it, the file was cut short (an MP4 whose index sits at the end) or damaged."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError:
        return False
    return head[4:8] in (b"ftyp", b"moov", b"mdat", b"free", b"wide") or head[:4] in (
        b"\x1a\x45\xdf\xa3",
        b"RIFF",
    )


def open_error(path: Path, exc: BaseException) -> InputError:
    """The user's error for a file FFmpeg refuses to open."""
    if _looks_like_a_container(path):
        return InputError(f"damaged or truncated video, cannot be opened ({_reason(exc)})", path)
    return InputError(f"not a readable video ({_reason(exc)})", path)


def _reason(exc: BaseException) -> str:
    text = getattr(exc, "strerror", None) or str(exc)
    text = text.split(":")[-1].strip() if ":" in text and "'" in text else text
    return text.strip() or type(exc).__name__


@contextlib.contextmanager
def open_container(path: Path) -> Iterator[av.container.InputContainer]:
    """Open ``path`` for reading; the container must have a video stream."""
    check_readable(path)
    try:
        container = av.open(str(path), mode="r")
    except (av.FFmpegError, OSError, UnicodeDecodeError) as exc:
        raise open_error(path, exc) from None
    try:
        if not container.streams.video:
            raise InputError("has no video stream", path)
        yield container
    finally:
        container.close()


def frame_rotation(frame: av.VideoFrame) -> int:
    """Counter-clockwise rotation in degrees (0, 90, 180, 270) from the display matrix.

    Rotating the stored picture by this angle counter-clockwise makes it upright (a phone video
    shot in portrait typically reads 270).
    """
    return round(float(frame.rotation or 0.0) / 90.0) % 4 * 90


def upright(image: np.ndarray, rotation: int) -> np.ndarray:
    """Apply a counter-clockwise rotation of 0/90/180/270 degrees to an (H, W, C) image."""
    if not rotation:
        return image
    return np.ascontiguousarray(np.rot90(image, k=rotation // 90))
