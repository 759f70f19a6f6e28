"""The end-to-end job (``mtvideo process``) as a Python API.

Names are imported on first use, so that reading the settings (as the CLI does for its defaults)
does not import the stages and their libraries.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mtvideo.lazy import lazy_getattr

if TYPE_CHECKING:
    from mtvideo.pipeline.outputs import output_paths
    from mtvideo.pipeline.process import Models, ProcessResult, process_video
    from mtvideo.pipeline.settings import ProcessSettings

__all__ = ["Models", "ProcessResult", "ProcessSettings", "output_paths", "process_video"]

_WHERE = {
    "Models": "process",
    "ProcessResult": "process",
    "process_video": "process",
    "output_paths": "outputs",
    "ProcessSettings": "settings",
}

__getattr__ = lazy_getattr(__name__, _WHERE)
