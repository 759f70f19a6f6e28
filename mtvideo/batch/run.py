"""A batch: discover videos, skip what is complete, run the rest, report, combine."""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mtvideo.batch.discover import VideoJob, discover
from mtvideo.batch.job import JobResult, run_job
from mtvideo.errors import InputError
from mtvideo.pipeline.manifest import is_complete, manifest_path, settings_hash, versions_for
from mtvideo.pipeline.outputs import discard_leftovers
from mtvideo.pipeline.process import output_paths
from mtvideo.pipeline.settings import ProcessSettings

log = logging.getLogger(__name__)

EXECUTORS = ("local", "dask")


@dataclass
class BatchResult:
    jobs: list[VideoJob]
    results: list[JobResult]
    report: Path
    combined: dict[str, Path] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def failed(self) -> list[JobResult]:
        return [r for r in self.results if r.status == "failed"]


def default_jobs() -> int:
    """One worker per core (each pose network then gets one thread)."""
    return max(1, os.cpu_count() or 1)


def check_jobs(jobs: int | None) -> None:
    """Refuse a worker count that cannot run anything (``None`` means one per core)."""
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs must be at least 1 (or left out for one per core), got {jobs}")


def run_batch(
    inputs: list[str | Path],
    out_root: Path,
    settings: ProcessSettings,
    jobs: int | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    force: bool = False,
    on_start: Callable[[list[VideoJob], list[JobResult | None]], None] | None = None,
    on_result: Callable[[int, JobResult], None] | None = None,
    on_progress: Callable[[int, int, int], None] | None = None,
) -> BatchResult:
    """Process every video found in ``inputs`` into ``out_root`` (mirroring the input tree).

    Args:
        jobs: parallel workers on this machine (None: one per core). 1 runs in this process.
        executor: ``local`` or ``dask`` (then ``scheduler`` is the scheduler's address).
        force: redo videos whose outputs are complete and current.
        on_start, on_result, on_progress: callbacks for a progress display.
    """
    if executor not in EXECUTORS:
        raise InputError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    check_jobs(jobs)
    t0 = time.perf_counter()
    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    found = discover(inputs, exclude=out_root)
    if not found:
        raise InputError(f"no video files found in {', '.join(map(str, inputs))}")
    settings_dict = settings.as_dict()
    settings_dict.pop("extra", None)
    sha = settings_hash(settings.manifest_dict())  # as each video's manifest records it
    versions = versions_for(settings)

    results, todo = _complete_ones(found, out_root, settings, sha, versions, force)
    if on_start is not None:
        on_start(found, results)
    for i, r in enumerate(results):
        if r is not None and on_result is not None:
            on_result(i, r)

    todo_jobs = [found[i] for i in todo]
    if todo_jobs:
        stream = _results_stream(
            todo_jobs,
            settings_dict,
            out_root,
            sha,
            versions,
            jobs,
            executor,
            scheduler,
            on_progress,
            force,
        )
        for k, result in stream:
            index = todo[k]
            results[index] = result
            if on_result is not None:
                on_result(index, result)

    final = [r for r in results if r is not None]
    from mtvideo.batch.report import write_combined, write_report

    report = out_root / "batch_report.csv"
    write_report(report, final)
    combined = write_combined(out_root, found, final, settings)
    return BatchResult(found, final, report, combined, time.perf_counter() - t0)


def _complete_ones(
    found: list[VideoJob],
    out_root: Path,
    settings: ProcessSettings,
    sha: str,
    versions: dict,
    force: bool,
) -> tuple[list[JobResult | None], list[int]]:
    """A "skipped" result for every video whose outputs are complete and current (none with
    ``force``), and the indices of the others, to run."""
    results: list[JobResult | None] = [None] * len(found)
    todo: list[int] = []
    inputs = settings.input_digests()  # the input files' hashes, as each manifest records them
    for i, job in enumerate(found):
        out_dir = out_root / job.rel.parent
        summary = output_paths(job.path, settings.with_output_dir(out_dir))["summary"]
        if force:
            complete, why = False, "forced"
        else:
            complete, why = is_complete(manifest_path(summary), job.path, sha, versions, inputs)
        if complete:
            discard_leftovers(job.path, settings.with_output_dir(out_dir))
            results[i] = JobResult(job.name, "skipped", output_dir=str(out_dir))
            _fill_counts(results[i], summary)
        else:
            log.debug("%s: %s", job.name, why)
            todo.append(i)
    return results, todo


def _results_stream(
    todo_jobs, settings_dict, out_root, sha, versions, jobs, executor, scheduler, on_progress, force
):
    """(index into ``todo_jobs``, result) as the executor finishes each video."""
    if executor == "dask":
        from mtvideo.batch.dask_executor import run_dask

        return run_dask(todo_jobs, settings_dict, out_root, sha, versions, scheduler or "", force)
    if (jobs or default_jobs()) <= 1 or len(todo_jobs) == 1:
        return _run_here(todo_jobs, settings_dict, out_root, sha, versions, on_progress, force)
    from mtvideo.batch.local import run_local

    workers = jobs or default_jobs()
    return run_local(todo_jobs, settings_dict, out_root, sha, versions, workers, on_progress, force)


def _run_here(jobs, settings_dict, out_root, sha, versions, on_progress, force):
    for k, job in enumerate(jobs):

        def progress(done: int, total: int, _k=k) -> None:
            if on_progress is not None:
                on_progress(_k, done, total)

        yield k, run_job(job, settings_dict, out_root, sha, versions, progress, force)


def _fill_counts(result: JobResult, summary_path: Path) -> None:
    import json

    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        result.frames = int(summary["counts"]["frames"])
        result.people = int(summary["counts"]["tracks"])
    except (OSError, KeyError, ValueError):
        pass
