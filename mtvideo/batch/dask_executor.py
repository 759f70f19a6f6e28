"""Scale-out on a Dask distributed cluster.

Why Dask rather than Ray: it is pure Python and pip-installable everywhere mtvideo runs, a
cluster is one ``dask scheduler`` plus ``dask worker ADDRESS`` per machine (or any deployment Dask
supports: SSH, Kubernetes, HPC job queues), tests can start a real local cluster in-process, and our
tasks are coarse (one video each) so its scheduler overhead is negligible. Workers need mtvideo
installed and the input and output folders on a shared file system (same paths).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from mtvideo.batch.discover import VideoJob
from mtvideo.batch.job import JobResult
from mtvideo.errors import InputError, ResourceError


def _run_on_worker(job, settings_dict, out_root, settings_sha, versions, force) -> JobResult:
    from mtvideo.batch.job import run_job

    return run_job(job, settings_dict, out_root, settings_sha, versions, force=force)


def run_dask(
    jobs: list[VideoJob],
    settings_dict: dict,
    out_root: Path,
    settings_sha: str,
    versions: dict,
    scheduler: str,
    force: bool = False,
) -> Iterator[tuple[int, JobResult]]:
    """Submit one task per video to the scheduler at ``scheduler``; yield results as they come."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ResourceError(
            "the dask executor needs the 'distributed' package: pip install 'mtvideo[dask]'"
        ) from None
    if not scheduler:
        raise InputError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as exc:
        raise ResourceError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
    try:
        futures = {}
        for index, job in enumerate(jobs):
            fut = client.submit(
                _run_on_worker,
                job,
                settings_dict,
                Path(out_root).resolve(),
                settings_sha,
                versions,
                force,
                pure=False,
                key=f"mtvideo-{index}-{job.name}",
            )
            futures[fut] = index
        for fut in as_completed(futures):
            index = futures[fut]
            try:
                yield index, fut.result()
            except Exception as exc:  # e.g. KilledWorker after repeated worker deaths
                error = f"{jobs[index].path}: dask task failed ({type(exc).__name__}: {exc})"
                yield index, JobResult(jobs[index].name, "failed", error=" ".join(error.split()))
    finally:
        client.close()
