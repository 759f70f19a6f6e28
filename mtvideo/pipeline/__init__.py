"""The end-to-end job (``mtvideo process``) as a Python API.

Names are imported on first use, so that reading the settings (as the CLI does for its defaults)
does not import the stages and their libraries.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mtvideo.pipeline.outputs import output_paths
    from mtvideo.pipeline.process import Models, ProcessResult, process_video
    from mtvideo.pipeline.settings import ProcessSettings

__all__ = ["Models", "ProcessResult", "ProcessSettings", "output_paths", "process_video"]

_WHERE = {
    "Models": "mtvideo.pipeline.process",
    "ProcessResult": "mtvideo.pipeline.process",
    "process_video": "mtvideo.pipeline.process",
    "output_paths": "mtvideo.pipeline.outputs",
    "ProcessSettings": "mtvideo.pipeline.settings",
}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'mtvideo.pipeline' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_WHERE[name]), name)
