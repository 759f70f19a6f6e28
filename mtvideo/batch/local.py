"""Parallel workers on one machine.

Each worker is a separate process (``spawn``, so nothing is inherited by accident) that loads the
models once and takes videos from a queue. A worker that dies (killed, out of memory) costs only the
video it was running, which is reported as failed; a fresh worker takes its place.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import queue
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from mtvideo.batch.discover import VideoJob
from mtvideo.batch.job import JobResult
from mtvideo.interrupts import interrupt_outside_imports


def _worker(
    tasks, results, settings_dict, out_root, settings_sha, versions, threads, force
) -> None:
    """Run videos from ``tasks`` until ``None``; Ctrl-C ends it quietly (the parent reports it).

    The process starts with SIGINT ignored (see :func:`_start_ignoring_sigint`), so Ctrl-C during
    its imports cannot print a traceback; from here on it raises KeyboardInterrupt again
    (outside imports: :func:`~mtvideo.interrupts.interrupt_outside_imports`), which lets the
    running video discard its temporary files before the worker returns.
    """
    signal.signal(signal.SIGINT, interrupt_outside_imports)
    try:
        os.environ.setdefault("OMP_NUM_THREADS", str(threads))
        import torch

        torch.set_num_threads(threads)
        from mtvideo.batch.job import run_job

        while True:
            item = tasks.get()
            if item is None:
                return
            index, job = item
            last = [0]

            def progress(done: int, total: int, _index=index, _last=last) -> None:
                if done - _last[0] >= 5 or done == total:
                    _last[0] = done
                    results.put(("progress", _index, done, total))

            res = run_job(job, settings_dict, out_root, settings_sha, versions, progress, force)
            results.put(("done", index, res))
    except KeyboardInterrupt:
        # the video has discarded its temporary files; end the process here, without the
        # interpreter's shutdown: the pose thread may still be inside the network, and C++
        # destructors racing it print "terminate called without an active exception"
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(0)


def _start_ignoring_sigint(proc) -> None:
    """Start ``proc`` with SIGINT ignored: a spawned interpreter keeps an inherited SIG_IGN, so a
    Ctrl-C that reaches the whole process group while it imports is dropped, not a traceback."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        proc.start()
    finally:
        signal.signal(signal.SIGINT, previous)


class _Slot:
    """One worker process and the video it is running."""

    def __init__(self, ctx, args) -> None:
        self.tasks = ctx.Queue()
        self.proc = ctx.Process(
            target=_worker, args=(self.tasks, *args), daemon=True, name="mtvideo-worker"
        )
        _start_ignoring_sigint(self.proc)
        self.index: int | None = None

    def give(self, index: int, job: VideoJob) -> None:
        self.index = index
        self.tasks.put((index, job))

    def stop(self) -> None:
        if self.proc.is_alive():
            self.tasks.put(None)

    def interrupt(self) -> None:
        """Pass Ctrl-C on (it reaches only this process when sent to its pid alone)."""
        if self.proc.is_alive() and self.proc.pid is not None:
            with contextlib.suppress(OSError):
                os.kill(self.proc.pid, signal.SIGINT)


def run_local(
    jobs: list[VideoJob],
    settings_dict: dict,
    out_root: Path,
    settings_sha: str,
    versions: dict,
    n_workers: int,
    on_progress: Callable[[int, int, int], None] | None = None,
    force: bool = False,
) -> Iterator[tuple[int, JobResult]]:
    """Run ``jobs`` on ``n_workers`` processes; yield ``(index, result)`` as videos finish."""
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    n_workers = max(1, min(n_workers, len(jobs)))
    threads = max(1, (os.cpu_count() or 1) // n_workers)
    args = (results, settings_dict, out_root, settings_sha, versions, threads, force)
    pending = list(enumerate(jobs))
    pending.reverse()  # pop() from the end keeps the discovery order
    slots = [_Slot(ctx, args) for _ in range(n_workers)]
    for slot in slots:
        slot.give(*pending.pop())
    deaths_without_progress = 0
    try:
        while any(slot.index is not None for slot in slots):
            try:
                msg = results.get(timeout=0.5)
            except queue.Empty:
                msg = None
            if msg is not None:
                kind, index = msg[0], msg[1]
                if kind == "progress":
                    deaths_without_progress = 0
                    if on_progress is not None:
                        on_progress(index, msg[2], msg[3])
                    continue
                slot = next(s for s in slots if s.index == index)
                slot.index = None
                deaths_without_progress = 0
                yield index, msg[2]
                if pending:
                    slot.give(*pending.pop())
                continue
            for i, slot in enumerate(slots):
                if slot.proc.is_alive() or slot.index is None:
                    continue
                code = slot.proc.exitcode
                why = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                index = slot.index
                error = f"{jobs[index].path}: worker died ({why})"
                yield index, JobResult(jobs[index].name, "failed", error=error)
                deaths_without_progress += 1
                slots[i] = _Slot(ctx, args)
                if deaths_without_progress > 2 * n_workers:
                    for idx, job in reversed(pending):
                        yield (
                            idx,
                            JobResult(job.name, "failed", error=f"{job.path}: workers keep dying"),
                        )
                    pending.clear()
                if pending:
                    slots[i].give(*pending.pop())
    except BaseException:  # Ctrl-C, or the consumer gave up (GeneratorExit): stop the videos now
        for slot in slots:
            slot.interrupt()
        raise
    finally:
        for slot in slots:
            slot.stop()
        for slot in slots:
            slot.proc.join(timeout=5)
            if slot.proc.is_alive():
                slot.proc.terminate()
                slot.proc.join(timeout=5)
