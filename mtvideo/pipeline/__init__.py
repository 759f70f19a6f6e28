"""The end-to-end job (``mtvideo process``) as a Python API."""

from mtvideo.pipeline.process import Models, ProcessResult, output_paths, process_video
from mtvideo.pipeline.settings import ProcessSettings

__all__ = ["Models", "ProcessResult", "ProcessSettings", "output_paths", "process_video"]
