"""The ``mtvideo`` command line: a thin Typer layer over the Python API.

Each stage keeps its commands in its own module here (``cli/<stage>.py``) with a
``register(app)`` function; this package only assembles them and turns :class:`MtvideoError`
into a one-line message and a non-zero exit code.
"""

from __future__ import annotations

from mtvideo.cli.app import app, main

__all__ = ["app", "main"]
