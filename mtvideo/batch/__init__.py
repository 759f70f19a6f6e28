"""Batch processing of folders: parallel, resumable, failure-isolated, scalable with Dask."""

from mtvideo.batch.discover import VideoJob, discover
from mtvideo.batch.run import BatchResult, run_batch

__all__ = ["BatchResult", "VideoJob", "discover", "run_batch"]
