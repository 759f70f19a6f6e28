"""Where mtvideo looks for weights and keeps its caches."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE_WEIGHTS = Path(__file__).resolve().parent / "weights"


def weights_dir() -> Path:
    """Folder of the installed pose weights (``$MTVIDEO_WEIGHTS_DIR`` overrides it).

    ``scripts/setup.sh`` puts the offline YOLO weights in ``<venv>/share/mtvideo/weights``.
    """
    env = os.environ.get("MTVIDEO_WEIGHTS_DIR")
    if env:
        return Path(env).expanduser()
    return Path(sys.prefix) / "share" / "mtvideo" / "weights"


def cache_dir() -> Path:
    """mtvideo's own cache (``$MTVIDEO_CACHE`` or ``$XDG_CACHE_HOME/mtvideo``)."""
    env = os.environ.get("MTVIDEO_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "mtvideo"


def torch_checkpoint_dir() -> Path:
    """Where torch (and so OpenPifpaf) caches downloaded checkpoints."""
    try:
        import torch.hub

        return Path(torch.hub.get_dir()) / "checkpoints"
    except ImportError:  # pragma: no cover - torch is a hard dependency
        return Path.home() / ".cache" / "torch" / "hub" / "checkpoints"
