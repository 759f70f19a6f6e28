"""User-facing errors.

Every problem caused by the user's input (a file, a value, a missing resource) is raised as an
:class:`MtvideoError` whose message is one line that names the file or value at fault and, where
possible, says how to fix it. The CLI prints it as ``error: <message>`` and exits non-zero; library
callers can catch it like any exception. Programming errors stay ordinary exceptions.
"""

from __future__ import annotations

from pathlib import Path


class MtvideoError(Exception):
    """An error the user can act on; ``str(err)`` is a single line."""

    exit_code = 2

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        message = " ".join(str(message).split())  # always one line
        if path is not None:
            message = f"{path}: {message}"
        super().__init__(message)
        self.path = None if path is None else Path(path)


class InputError(MtvideoError):
    """A file or value given by the user cannot be used (corrupt, wrong type, malformed)."""


class ResourceError(MtvideoError):
    """Something the job needs is not available (weights, a package, a device)."""

    exit_code = 1
