"""mtvideo: metric pedestrian trajectories from monocular video (MonoTransmotion).

``mtvideo.process_video(path, settings)`` runs the whole job; see :mod:`mtvideo.pipeline`. The
heavy stages are imported on first use, so ``import mtvideo`` stays cheap.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["ProcessSettings", "__version__", "process_video"]


def __getattr__(name: str) -> Any:
    if name in ("process_video", "ProcessSettings"):
        from mtvideo import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module 'mtvideo' has no attribute {name!r}")
