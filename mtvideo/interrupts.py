"""Ctrl-C that never ends in an "Exception ignored" traceback.

Python runs a SIGINT handler in the main thread between two bytecodes, wherever that is. Inside
the import machinery (a module lock's weakref callback, while another thread imports too) the
KeyboardInterrupt it raises cannot propagate: the interpreter prints it as an ignored exception
and goes on. ``mtvideo`` imports lazily and in background threads while the pose network runs,
so a Ctrl-C can land there; :func:`interrupt_outside_imports` delivers it again a moment later.
"""

from __future__ import annotations

import os
import signal
import threading

#: how soon a Ctrl-C that arrived inside an import is delivered again (seconds)
RESIGNAL_S = 0.05


def interrupt_outside_imports(signum: int, frame) -> None:
    """SIGINT handler: KeyboardInterrupt, except while the main thread is inside the import
    machinery; then the signal is sent again :data:`RESIGNAL_S` later, until it lands outside."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            timer = threading.Timer(RESIGNAL_S, os.kill, (os.getpid(), signal.SIGINT))
            timer.daemon = True
            timer.start()
            return
        frame = frame.f_back
    raise KeyboardInterrupt


def install() -> None:
    """Use :func:`interrupt_outside_imports` for SIGINT unless Ctrl-C is ignored (a background
    job) or handled by someone else already."""
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, interrupt_outside_imports)
