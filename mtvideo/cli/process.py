"""``mtvideo process``: the main job on one or more videos."""

from __future__ import annotations

import glob
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mtvideo.cli.console import INTERRUPTED_EXIT, console, err_console, progress_bar
from mtvideo.errors import InputError, MtvideoError
from mtvideo.pipeline.settings import (
    CameraSettings,
    ModelSettings,
    OutputSettings,
    PoseSettings,
    ProcessSettings,
    TrackerSettings,
)

_D = ProcessSettings()  # the single source of defaults


def process(
    videos: Annotated[
        list[Path], typer.Argument(help="Video files, folders (searched recursively) or globs.")
    ],
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Output folder (default: beside input).")
    ] = _D.output.dir,
    pose: Annotated[
        str, typer.Option(help="Pose backend: auto, openpifpaf or yolo.")
    ] = _D.pose.backend,
    checkpoint: Annotated[
        str | None, typer.Option(help="OpenPifpaf checkpoint name/path or YOLO weights path.")
    ] = _D.pose.checkpoint,
    imgsz: Annotated[int | None, typer.Option(help="YOLO inference size.")] = _D.pose.imgsz,
    poses: Annotated[
        Path | None, typer.Option(help="Use precomputed poses (OpenPifpaf JSON / JSON lines).")
    ] = _D.pose.poses_file,
    camera: Annotated[
        Path | None, typer.Option(help="Camera JSON (K, dist, pose); see the README.")
    ] = _D.camera.file,
    hfov: Annotated[
        float, typer.Option(help="Horizontal FOV (deg) assumed without --camera.")
    ] = _D.camera.hfov_deg,
    height: Annotated[
        float, typer.Option(help="Camera height (m) assumed without --camera.")
    ] = _D.camera.height_m,
    fps: Annotated[float | None, typer.Option(help="Override the video's frame rate.")] = _D.fps,
    start: Annotated[float | None, typer.Option(help="Start time (s).")] = _D.start_s,
    end: Annotated[float | None, typer.Option(help="End time (s).")] = _D.end_s,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = _D.device,
    fmt: Annotated[
        str, typer.Option("--format", help="Trajectory tables: csv, parquet or csv,parquet.")
    ] = ",".join(_D.output.formats),
    video: Annotated[
        bool, typer.Option("--video/--no-video", help="Annotated MP4.")
    ] = _D.output.video,
    keypoints: Annotated[
        bool, typer.Option("--keypoints", help="Add the 51 keypoint columns to the CSV.")
    ] = _D.output.keypoints,
    model: Annotated[
        Path | None, typer.Option(help="MonoTransmotion checkpoint (default: shipped).")
    ] = _D.model.checkpoint,
    det_thresh: Annotated[
        float, typer.Option(help="Tracker detection-score threshold.")
    ] = _D.tracker.det_thresh,
    appearance: Annotated[
        bool, typer.Option(help="Tracker appearance cue (colour descriptor).")
    ] = _D.tracker.appearance,
    cmc: Annotated[
        bool, typer.Option(help="Camera-motion compensation (moving cameras).")
    ] = _D.tracker.cmc,
    predictor: Annotated[
        str,
        typer.Option(
            help="Trajectory predictor: mt (the model), cv (constant velocity) or kalman."
        ),
    ] = _D.model.predictor,
    ground_fusion: Annotated[
        bool,
        typer.Option(
            help="Place people where their feet are seen, fused with the model's position "
            "(needs a camera pose: a camera file or the self-calibration)."
        ),
    ] = _D.model.ground_fusion,
    tracker_option: Annotated[
        list[str] | None,
        typer.Option(
            help="A further tracker setting as NAME=VALUE, repeatable (e.g. max_age=40, "
            "min_hits=2, iou_threshold=0.25; see docs/tracking.md)."
        ),
    ] = None,
    complete_tracks: Annotated[
        bool,
        typer.Option(
            help="Offline: output a confirmed track's frames from its birth, not its confirmation."
        ),
    ] = _D.tracker.complete_tracks,
    interpolate_gap: Annotated[
        float,
        typer.Option(help="Offline: bridge a track's gaps up to this long, in seconds (0: off)."),
    ] = _D.tracker.interpolate_gap_s,
    self_calibration: Annotated[
        bool,
        typer.Option(
            help="Without --camera, estimate the camera from the people in the video "
            "(--no-self-calibration: the level default camera of --hfov and --height)."
        ),
    ] = _D.camera.self_calibration,
    stature_m: Annotated[
        float, typer.Option(help="Mean stature of the people, for self-calibration (m).")
    ] = _D.camera.stature_m,
    analysis_fps: Annotated[
        float,
        typer.Option(
            help="Analyse frames at about this rate (0: every frame); the MP4 keeps every frame."
        ),
    ] = _D.analysis_fps,
    kp_threshold: Annotated[
        float | None,
        typer.Option(
            help="Keypoint confidence the model needs (default: the pose backend's); a person "
            "with fewer than 7 keypoints over it keeps its 7 most confident."
        ),
    ] = _D.pose.keypoint_threshold,
    jobs: Annotated[
        int | None, typer.Option(help="Parallel workers for folders (default: one per core).")
    ] = None,
    executor: Annotated[str, typer.Option(help="Batch executor: local or dask.")] = "local",
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler address, with --executor dask.")
    ] = None,
    force: Annotated[bool, typer.Option(help="Redo videos whose outputs are complete.")] = False,
) -> None:
    """Turn videos into per-frame metric trajectories, an annotated MP4 and a BEV plot.

    One video runs here with a progress bar. Folders, globs or several videos run as a batch:
    outputs mirror the input tree under --output, complete videos are skipped on a re-run, a bad
    file is reported and the others go on; batch_report.csv and all_tracks.* sum it up.
    """

    from mtvideo.batch.run import check_jobs

    check_jobs(jobs)
    settings = ProcessSettings(
        pose=PoseSettings(
            backend=pose,
            checkpoint=checkpoint,
            imgsz=imgsz,
            poses_file=poses,
            keypoint_threshold=kp_threshold,
        ),
        tracker=TrackerSettings(
            det_thresh=det_thresh,
            appearance=appearance,
            cmc=cmc,
            options=_tracker_options(tracker_option or []),
            complete_tracks=complete_tracks,
            interpolate_gap_s=interpolate_gap,
        ),
        camera=CameraSettings(
            file=camera,
            self_calibration=self_calibration,
            stature_m=stature_m,
            hfov_deg=hfov,
            height_m=height,
        ),
        model=ModelSettings(checkpoint=model, ground_fusion=ground_fusion, predictor=predictor),
        output=OutputSettings(
            dir=output, formats=tuple(fmt.split(",")), video=video, keypoints=keypoints
        ),
        device=device,
        fps=fps,
        start_s=start,
        end_s=end,
        analysis_fps=analysis_fps,
    )
    single = (
        len(videos) == 1
        and not videos[0].is_dir()
        and not glob.has_magic(str(videos[0]))
        and executor == "local"
    )
    if executor == "local":  # a Dask cluster's workers may have the GPU this machine lacks
        from mtvideo.pose.base import resolve_device

        resolve_device(device)  # the check `mtvideo poses` makes, before any model loads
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


def _tracker_options(items: list[str]) -> dict:
    """``NAME=VALUE`` strings → settings; values are read as JSON (numbers, true/false, null)
    and otherwise kept as text."""
    import json

    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--tracker-option takes NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = json.loads(text)
        except json.JSONDecodeError:
            out[name.strip()] = text
    return out


def _process_one(path: Path, settings: ProcessSettings, force: bool) -> None:
    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.outputs import outputs_current

    if not force and path.is_file() and outputs_current(path, settings)[0]:
        console.print(f"{path.name}: outputs are complete and up to date (--force redoes them)")
        return
    results = []
    bar = progress_bar("frames  {task.fields[fps]} fps")
    task = bar.add_task(path.name, total=None, fps="–")

    def on_progress(done: int, total: int) -> None:
        if not bar.live.is_started:  # shown from the first frame: a refusal stays one line
            bar.start()
        elapsed = bar.tasks[0].elapsed or 0.0
        rate = f"{done / elapsed:.1f}" if elapsed > 0 else "–"
        bar.update(task, completed=done, total=total, fps=rate)

    try:
        results.append(process_video(path, settings, None, on_progress))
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
