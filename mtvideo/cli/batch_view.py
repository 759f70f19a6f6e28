"""The batch's progress display and final table (``mtvideo process DIR ...``)."""

from __future__ import annotations

import time
from pathlib import Path

from rich.table import Table

from mtvideo.cli.console import console, print_error, progress_bar
from mtvideo.pipeline.settings import ProcessSettings


def run_batch_with_progress(
    inputs: list[Path],
    output: Path,
    settings: ProcessSettings,
    jobs: int | None,
    executor: str,
    scheduler: str | None,
    force: bool,
) -> int:
    """Run the batch with one overall progress display; return the exit code (0 or 1)."""
    from mtvideo.batch import run_batch

    frames_done: dict[int, int] = {}
    t0 = time.perf_counter()
    with progress_bar("{task.fields[fps]} frames/s") as bar:
        task = bar.add_task("videos", total=None, fps="–")

        def rate() -> str:
            elapsed = time.perf_counter() - t0
            return f"{sum(frames_done.values()) / elapsed:.1f}" if elapsed > 0 else "–"

        def on_start(found, results) -> None:
            bar.update(task, total=len(found))

        def on_result(index: int, result) -> None:
            if result.status == "failed":
                print_error(result.error)
            bar.advance(task)
            bar.update(task, fps=rate())

        def on_progress(index: int, done: int, total: int) -> None:
            # a video without a camera file runs two passes over its frames (the
            # self-calibration's, with the pose network, then the main one): count each once
            frames_done[index] = max(done, frames_done.get(index, 0))
            bar.update(task, fps=rate())

        try:
            result = run_batch(
                inputs,
                output,
                settings,
                jobs,
                executor,
                scheduler,
                force,
                on_start,
                on_result,
                on_progress,
            )
        except BaseException:
            bar.live.transient = True  # the error or "interrupted" line is all that stays
            raise
    table = Table(
        title=f"mtvideo batch: {len(result.jobs)} videos in {result.seconds:.1f} s",
        title_justify="left",
    )
    for col in ("video", "status", "frames", "people", "seconds", "error"):
        table.add_column(col, justify="right" if col in ("frames", "people", "seconds") else "left")
    style = {"done": "green", "skipped": "cyan", "failed": "red"}
    for r in result.results:
        table.add_row(
            r.video,
            f"[{style[r.status]}]{r.status}[/]",
            str(r.frames),
            str(r.people),
            f"{r.seconds:.1f}",
            r.error,
        )
    console.print(table)
    console.print(f"report: {result.report}")
    for path in result.combined.values():
        console.print(f"combined: {path}")
    return 1 if result.failed else 0
