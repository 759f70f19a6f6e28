"""Importing OpenPifpaf 0.13 next to current libraries.

OpenPifpaf 0.13.11 (its last release) calls ``matplotlib.cm.get_cmap`` at import time, which
matplotlib 3.9 removed. :func:`import_openpifpaf` restores that one function, with the old
behaviour, before importing it, and silences the PendingDeprecationWarnings its import emits;
nothing else is changed.
"""

from __future__ import annotations

import importlib
import warnings
from types import ModuleType


def _restore_get_cmap() -> None:
    try:
        import matplotlib
        import matplotlib.cm
    except ImportError:  # OpenPifpaf skips its visualizers without matplotlib
        return
    if hasattr(matplotlib.cm, "get_cmap"):
        return

    def get_cmap(name=None, lut=None):
        cmap = matplotlib.colormaps.get_cmap(name)
        return cmap if lut is None else cmap.resampled(lut)

    matplotlib.cm.get_cmap = get_cmap


def import_openpifpaf() -> ModuleType:
    """Import and return ``openpifpaf`` (raises ImportError/OSError as the import does)."""
    _restore_get_cmap()
    with warnings.catch_warnings():
        # its visualizers call colormap methods that matplotlib plans to deprecate
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        return importlib.import_module("openpifpaf")
