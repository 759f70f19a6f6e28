"""``mtvideo process``: the main job on one or more videos."""

from __future__ import annotations

import glob
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mtvideo.cli.console import INTERRUPTED_EXIT, console, err_console, progress_bar
from mtvideo.cli.dataclass_options import options_from
from mtvideo.cli.process_options import PROCESS_OPTIONS
from mtvideo.errors import InputError, MtvideoError
from mtvideo.pipeline.settings import ProcessSettings


@options_from(ProcessSettings(), PROCESS_OPTIONS, "settings")
def process(
    videos: Annotated[
        list[Path], typer.Argument(help="Video files, folders (searched recursively) or globs.")
    ],
    settings: ProcessSettings,  # every option of PROCESS_OPTIONS, in that order
    jobs: Annotated[
        int | None, typer.Option(help="Parallel workers for folders (default: one per core).")
    ] = None,
    executor: Annotated[str, typer.Option(help="Batch executor: local or dask.")] = "local",
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler address, with --executor dask.")
    ] = None,
    force: Annotated[
        bool,
        typer.Option(
            help="Redo videos whose outputs are complete; use poses made from another video; "
            "replace outputs of another input with the same stem."
        ),
    ] = False,
) -> None:
    """Turn videos into per-frame metric trajectories, an annotated MP4 and a BEV plot.

    One video runs here with a progress bar. Folders, globs or several videos run as a batch:
    outputs mirror the input tree under --output, complete videos are skipped on a re-run, a bad
    file is reported and the others go on; batch_report.csv and all_tracks.* sum it up.
    """

    from mtvideo.batch.run import check_jobs

    check_jobs(jobs)
    if scheduler is not None and executor != "dask":
        raise InputError(f"--scheduler is only used with --executor dask, not {executor!r}")
    output = settings.output.dir
    single = (
        len(videos) == 1
        and not videos[0].is_dir()
        and not glob.has_magic(str(videos[0]))
        and executor == "local"
    )
    if executor == "local":  # a Dask cluster's workers may have the GPU this machine lacks
        from mtvideo.pose.base import resolve_device

        resolve_device(settings.device)  # the check `mtvideo poses` makes, before any model loads
    if single:
        _process_one(videos[0], settings, force)
        return
    if output is None:
        if len(videos) == 1 and videos[0].is_dir():
            output = videos[0]
        else:
            raise MtvideoError("processing several inputs needs --output DIR")
    from mtvideo.cli.batch_view import run_batch_with_progress

    try:
        code = run_batch_with_progress(videos, output, settings, jobs, executor, scheduler, force)
    except KeyboardInterrupt:  # complete videos have their manifests: a re-run skips them
        err_console.print("interrupted, re-run to resume")
        raise typer.Exit(INTERRUPTED_EXIT) from None
    raise typer.Exit(code)


def _process_one(path: Path, settings: ProcessSettings, force: bool) -> None:
    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.outputs import discard_leftovers, outputs_current

    if not force and path.is_file() and outputs_current(path, settings)[0]:
        discard_leftovers(path, settings)
        console.print(f"{path.name}: outputs are complete and up to date (--force redoes them)")
        return
    results = []
    bar = progress_bar("frames  {task.fields[fps]} fps")
    task = bar.add_task(path.name, total=None, fps="–")

    def on_progress(done: int, total: int) -> None:
        if not bar.live.is_started:  # shown from the first frame: a refusal stays one line
            bar.start()
        elapsed = bar.tasks[task].elapsed or 0.0
        rate = f"{done / elapsed:.1f}" if elapsed > 0 else "–"
        bar.update(task, completed=done, total=total, fps=rate)

    def on_stage(name: str) -> None:
        # without a camera file the pose network runs on every frame for the self-calibration
        # first; the main pass (tracking, the model, the outputs) then gets a bar of its own
        nonlocal task
        if name == "calibration":
            bar.update(task, description=f"{path.name}: calibrating")
        elif bar.tasks[task].completed:
            bar.update(task, description=f"{path.name}: calibrated")
            bar.stop_task(task)
            task = bar.add_task(path.name, total=None, fps="–")

    try:
        results.append(process_video(path, settings, None, on_progress, force, on_stage))
    except BaseException:
        bar.live.transient = True  # the error or "interrupted" line is all that stays
        raise
    finally:
        if bar.live.is_started:
            bar.stop()
    console.print(_summary_table(results))


def _summary_table(results) -> Table:
    table = Table(title="mtvideo process", title_justify="left")
    for col in ("video", "frames", "tracks", "> 3 s", "rows", "predicted", "fps", "outputs"):
        table.add_column(col, justify="left" if col in ("video", "outputs") else "right")
    for r in results:
        counts = r.summary["counts"]
        folder = next(iter(r.outputs.values())).parent
        table.add_row(
            r.video.name,
            str(r.frames),
            str(r.tracks),
            str(counts["tracks_longer_than_3s"]),
            str(r.rows),
            str(counts["rows_with_prediction"]),
            f"{r.summary['frames_per_s']:.2f}",
            f"{folder}/{r.video.stem}.*",
        )
    return table


def register(app: typer.Typer) -> None:
    """Add ``process`` to ``app``."""
    app.command()(process)
