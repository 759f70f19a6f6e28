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


class PendingFile:
    """A file written under a temporary name beside ``path``, then renamed into place.

    The one temporary-file-then-rename of the package: every output (tables, the MP4, the BEV
    plot, the JSON files) is written to :attr:`temp` and becomes visible under ``path`` only by
    :meth:`commit`, so a failed run never leaves a half-written file under the final name. The
    temporary name keeps the destination's suffix (or ``suffix``) so libraries that look at the
    extension (PyAV, pandas, matplotlib) behave as for the final name.
    """

    def __init__(self, path: str | Path, suffix: str | None = None) -> None:
        self.path = Path(path)
        self.temp = temp_beside(self.path, self.path.suffix if suffix is None else suffix)

    def commit(self) -> None:
        """Move the finished temporary file into place."""
        os.replace(self.temp, self.path)

    def discard(self) -> None:
        """Remove the temporary file, if it is still there."""
        with contextlib.suppress(OSError):
            self.temp.unlink()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds and
    remove it on any exception (:class:`PendingFile` as a context manager)."""
    pending = PendingFile(path)
    try:
        yield pending.temp
        pending.commit()
    except BaseException:
        pending.discard()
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
