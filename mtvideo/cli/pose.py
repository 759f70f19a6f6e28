"""Commands of the pose stage: ``mtvideo poses``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mtvideo.pipeline.settings import PoseSettings
from mtvideo.pose.openpifpaf_backend import (
    DEFAULT_INSTANCE_THRESHOLD,
    DEFAULT_KEYPOINT_THRESHOLD,
)
from mtvideo.pose.select import AUTO, pose_choices
from mtvideo.pose.weights import DEFAULT_OPENPIFPAF_CHECKPOINT, DEFAULT_YOLO_WEIGHTS
from mtvideo.pose.yolo_backend import DEFAULT_CONF, DEFAULT_IMGSZ


def _check_pose(value: str) -> str:
    if value not in pose_choices():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(pose_choices())}")
    return value


def poses(
    video: Annotated[Path, typer.Argument(help="Input video (any format FFmpeg reads).")],
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help="JSON-lines file to write (one OpenPifpaf-style line a frame)."
        ),
    ],
    pose: Annotated[
        str,
        typer.Option(
            callback=_check_pose,
            help=(
                f"Pose backend: {', '.join(pose_choices())}. auto: OpenPifpaf when its checkpoint "
                "is cached or downloadable, else YOLO (offline)."
            ),
        ),
    ] = AUTO,
    device: Annotated[str, typer.Option(help="cpu, cuda, cuda:N or auto.")] = "auto",
    checkpoint: Annotated[
        str | None,
        typer.Option(
            help=(
                "OpenPifpaf checkpoint name or file (default "
                f"{DEFAULT_OPENPIFPAF_CHECKPOINT}), or YOLO weights file with --pose yolo "
                f"(default the offline {DEFAULT_YOLO_WEIGHTS}). Files are unpickled: trusted only."
            )
        ),
    ] = None,
    imgsz: Annotated[
        int | None, typer.Option(help=f"YOLO inference size in pixels (default {DEFAULT_IMGSZ}).")
    ] = None,
    conf: Annotated[
        float | None, typer.Option(help=f"YOLO person confidence (default {DEFAULT_CONF}).")
    ] = None,
    runtime: Annotated[
        str, typer.Option(help="YOLO runtime: auto (as process), torch, openvino, onnxruntime.")
    ] = PoseSettings.runtime,
    long_edge: Annotated[
        int | None,
        typer.Option(help="OpenPifpaf: rescale the long edge to this many pixels (default none)."),
    ] = None,
    keypoint_threshold: Annotated[
        float | None,
        typer.Option(help=f"OpenPifpaf keypoint threshold (default {DEFAULT_KEYPOINT_THRESHOLD})."),
    ] = None,
    instance_threshold: Annotated[
        float | None,
        typer.Option(help=f"OpenPifpaf instance threshold (default {DEFAULT_INSTANCE_THRESHOLD})."),
    ] = None,
    fps: Annotated[
        float | None, typer.Option(help="Frame rate to assume instead of the stored one.")
    ] = None,
    start: Annotated[float | None, typer.Option(help="Start time in seconds.")] = None,
    end: Annotated[float | None, typer.Option(help="End time in seconds (exclusive).")] = None,
    batch_size: Annotated[int, typer.Option(min=1, help="Frames per network call.")] = 1,
    overwrite: Annotated[bool, typer.Option(help="Replace existing output files.")] = False,
) -> None:
    """Run only the 2D pose stage and write OpenPifpaf-style JSON lines (frame index and time)."""
    from mtvideo.pose.run import check_output, metadata_path
    from mtvideo.pose.select import select_estimator

    check_output(output, overwrite)  # before loading any model
    check_output(metadata_path(output), overwrite)
    if not video.is_file():
        from mtvideo.errors import InputError

        raise InputError("video file not found", video)
    selection = select_estimator(
        pose,
        device=device,
        checkpoint=checkpoint,
        imgsz=imgsz,
        conf=conf,
        runtime=runtime,
        long_edge=long_edge,
        keypoint_threshold=keypoint_threshold,
        instance_threshold=instance_threshold,
    )
    _run_and_report(video, output, selection, fps, start, end, batch_size, overwrite)


def _run_and_report(
    video: Path,
    output: Path,
    selection,
    fps: float | None,
    start: float | None,
    end: float | None,
    batch_size: int,
    overwrite: bool,
) -> None:
    """Run the pose stage with a progress bar and print what it found."""
    from mtvideo.cli.console import console, progress_bar
    from mtvideo.pose.run import run_poses

    with progress_bar(transient=True) as bar:
        task = bar.add_task(f"poses ({selection.name})", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total or None)

        summary = run_poses(
            video,
            output,
            selection,
            fps=fps,
            start_s=start,
            end_s=end,
            batch_size=batch_size,
            overwrite=overwrite,
            progress=progress,
        )
    info = summary.pose
    console.print(
        f"{summary.frames} frames, {summary.people} people "
        f"({summary.people_per_frame:.1f} per frame) with {info['backend']} "
        f"{info.get('version', '')} in {summary.seconds:.1f} s "
        f"({summary.seconds_per_frame:.3f} s/frame) → {summary.output} "
        f"(metadata {summary.metadata.name})"
    )


def register(app: typer.Typer) -> None:
    """Add this stage's commands to ``app``."""
    app.command()(poses)
