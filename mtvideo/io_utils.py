"""Atomic file output.

Outputs are written to a temporary file in the destination folder and renamed into place only when
complete, so an interrupted run never leaves a half-written file under the final name.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Literal


def file_digest(path: str | Path, algorithm: str = "sha256") -> str:
    """Hex digest of a file's content, read in chunks."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, algorithm).hexdigest()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def temp_beside(path: str | Path, suffix: str = "") -> Path:
    """Create an empty temporary file next to ``path`` with the permissions of a normal file.

    ``mkstemp`` creates files readable by the owner only; outputs should get the usual
    ``0o666 & ~umask`` once renamed into place.
    """
    path = Path(path)
    # the whole final name in the prefix: leftovers of ``clip.tracks.csv`` never match those of
    # ``clip.b.tracks.csv`` (see :func:`remove_leftovers`)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".part{suffix}", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
    finally:
        os.close(fd)
    return Path(name)


def remove_leftovers(paths: list[Path]) -> None:
    """Delete the temporary files that interrupted writes of exactly these ``paths`` left."""
    for path in paths:
        if path.parent.is_dir():
            for part in path.parent.glob(f".{glob.escape(path.name)}.*.part*"):
                with contextlib.suppress(OSError):
                    part.unlink()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds.

    The temporary file keeps the destination's suffix so libraries that look at the extension
    (PyAV, pandas) behave as for the final name. On any exception it is removed.
    """
    path = Path(path)
    tmp = temp_beside(path, path.suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(
    path: str | Path, mode: Literal["w", "wb"] = "w", encoding: str | None = "utf-8"
) -> Iterator[IO]:
    """Open ``path`` for writing atomically (text by default, ``"wb"`` for bytes)."""
    with atomic_path(path) as tmp:
        if "b" in mode:
            with open(tmp, mode) as fh:
                yield fh
        else:
            with open(tmp, mode, encoding=encoding, newline="") as fh:
                yield fh
