"""mtvideo: metric pedestrian trajectories from monocular video (MonoTransmotion).

``mtvideo.process_video(path, settings)`` runs the whole job; see :mod:`mtvideo.pipeline`. The
heavy stages are imported on first use, so ``import mtvideo`` stays cheap.
"""

from __future__ import annotations

from mtvideo.lazy import lazy_getattr

__version__ = "0.1.0"
__all__ = ["ProcessSettings", "__version__", "process_video"]

__getattr__ = lazy_getattr(__name__, {"process_video": "pipeline", "ProcessSettings": "pipeline"})
