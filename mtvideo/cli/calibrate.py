"""``mtvideo calibrate``: a camera file from the people in a video, or from measured points."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from mtvideo.errors import InputError

_SAMPLE_FRAMES = 100


def _check_pose(value: str) -> str:
    from mtvideo.pose.select import pose_choices

    if value not in pose_choices():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(pose_choices())}")
    return value


def calibrate(
    video: Annotated[Path, typer.Argument(help="Input video (any format FFmpeg reads).")],
    output: Annotated[
        Path | None,
        typer.Option(
            "--output", "-o", help="Camera JSON to write (default ./<video stem>.camera.json)."
        ),
    ] = None,
    start: Annotated[float | None, typer.Option(help="Start time in seconds.")] = None,
    end: Annotated[float | None, typer.Option(help="End time in seconds (exclusive).")] = None,
    stature_m: Annotated[
        float, typer.Option(help="Mean stature of the people (prior; ± 0.09 m per person).")
    ] = 1.70,
    ground_distance: Annotated[
        str | None,
        typer.Option(
            help="U1,V1,U2,V2,METRES: two image points on the ground and their distance; "
            "fixes the scale of the self-calibration (its angles stay)."
        ),
    ] = None,
    points: Annotated[
        Path | None,
        typer.Option(help="CSV of ≥ 4 measured ground points u,v,x_m,y_m (solvePnP instead)."),
    ] = None,
    camera: Annotated[
        Path | None,
        typer.Option(help="With --points: camera JSON whose K (and dist) to use."),
    ] = None,
    pose: Annotated[
        str, typer.Option(callback=_check_pose, help="Pose backend: auto, openpifpaf or yolo.")
    ] = "auto",
    poses: Annotated[
        Path | None, typer.Option(help="Use precomputed poses (OpenPifpaf JSON / JSON lines).")
    ] = None,
    frames: Annotated[
        int, typer.Option(min=10, help="Frames to sample over the video for the people.")
    ] = _SAMPLE_FRAMES,
    scene_lines: Annotated[
        bool, typer.Option(help="Also use the scene's vertical edges (walls, poles).")
    ] = True,
    checkpoint: Annotated[
        str | None, typer.Option(help="OpenPifpaf checkpoint name/path or YOLO weights path.")
    ] = None,
    device: Annotated[str, typer.Option(help="cpu, cuda, cuda:N or auto.")] = "auto",
    fps: Annotated[float | None, typer.Option(help="Override the video's frame rate.")] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace existing output files.")] = False,
) -> None:
    """Estimate the camera (focal length, height, pitch, roll) from the people walking in the
    video, or solve it from measured ground points with --points; writes the camera JSON that
    --camera reads and <stem>.calibration.png to check it by eye."""
    from mtvideo.pose.run import check_output

    if not video.is_file():
        raise InputError("video file not found", video)
    if not 1.0 <= stature_m <= 2.2:
        raise InputError(f"--stature-m must lie between 1.0 and 2.2, got {stature_m}")
    if camera is not None and points is None:
        raise InputError("--camera is only used with --points (its K and dist)")
    if start is not None and end is not None and end <= start:
        raise InputError(f"--end ({end}) must be after --start ({start})")
    gd = _ground_distance(ground_distance, points, video, fps)
    output = Path(f"{video.stem}.camera.json") if output is None else output
    check_output(output, overwrite)
    png = output.with_name(f"{video.stem}.calibration.png")
    check_output(png, overwrite)

    if points is not None:
        _calibrate_from_points(video, points, camera, fps, start, end, output, png)
        return

    _calibrate_from_people(
        video,
        output,
        png,
        gd,
        stature_m,
        (poses, pose, checkpoint, device, fps, start, end, frames, scene_lines),
    )


def _calibrate_from_people(video, output, png, gd, stature_m, sampling) -> None:
    """The self-calibration branch of ``calibrate``: sample the people, fit, write or refuse."""
    from mtvideo.calibration import self_calibrate
    from mtvideo.calibration.check_image import draw_check_image, write_png
    from mtvideo.cli.console import console, err_console
    from mtvideo.io_utils import atomic_open

    sample, image, size, backdrop = _people_sample(video, *sampling)
    lines = backdrop.segments()
    result = self_calibrate(sample, size, stature_m=stature_m, ground_distance=gd, lines=lines)
    console.print(_people_table(result))
    if not result.ok:
        err_console.print(
            f"[bold yellow]warning:[/] cannot self-calibrate {video.name}: {result.reason}; "
            "nothing written (mtvideo process falls back to its default camera)"
        )
        raise typer.Exit(1)
    _write_json(atomic_open, output, result.to_json())
    best = max(sample, key=lambda s: len(s[1]))[1] if sample else []
    check = draw_check_image(
        image, result.camera(size), people=best, ground_distance=gd, lines=result.vertical_lines
    )
    write_png(png, check)
    console.print(f"camera → {output}, check image → {png}")


def _calibrate_from_points(
    video: Path,
    points: Path,
    camera: Path | None,
    fps: float | None,
    start: float | None,
    end: float | None,
    output: Path,
    png: Path,
) -> None:
    """``calibrate --points``: solve the camera from measured ground points, write it and its
    check image."""
    from mtvideo.calibration.check_image import draw_check_image, write_png
    from mtvideo.calibration.points import (
        calibrate_from_points,
        check_fit,
        check_points_in_image,
        read_points,
    )
    from mtvideo.cli.console import console
    from mtvideo.io_utils import atomic_open

    pts = read_points(points)
    image, size = _middle_frame(video, fps, start, end)
    check_points_in_image(pts, size, points)
    K = dist = None
    if camera is not None:
        from mtvideo.camera import Camera

        cam_file = Camera.from_file(camera, size)
        K, dist = cam_file.K, cam_file.dist
    result = calibrate_from_points(pts, size, K, dist, source=f"points {points.name}")
    check_fit(result, pts, points)
    _write_json(atomic_open, output, result.to_json())
    write_png(png, draw_check_image(image, result.camera, points=pts))
    console.print(_points_table(result))
    console.print(f"camera → {output}, check image → {png}")


def _ground_distance(value: str | None, points: Path | None, video: Path, fps):
    """The parsed ``--ground-distance``, checked against the image before any frame is
    analysed."""
    if value is None:
        return None
    from mtvideo.calibration.ground_distance import check_inside, parse_ground_distance
    from mtvideo.video import open_video

    if points is not None:
        raise InputError("--ground-distance scales the self-calibration: not with --points")
    gd = parse_ground_distance(value)
    with open_video(video, fps=fps) as reader:
        check_inside(gd, reader.size)
    return gd


def _write_json(atomic_open, path: Path, data: dict) -> None:
    with atomic_open(path) as fh:
        json.dump(data, fh, indent=2, ensure_ascii=False)
        fh.write("\n")


def _middle_frame(video: Path, fps, start, end):
    """The frame in the middle of the range, and the image size."""
    from mtvideo.video import open_video

    with open_video(video, fps=fps, start_s=start, end_s=end) as reader:
        n = max(1, reader.expected_frames())
        image = None
        for i, frame in enumerate(reader):
            image = frame.image
            if i >= n // 2:
                break
        if image is None:
            raise InputError("no frames in the selected time range", video)
        return image, reader.size


def _people_sample(video, poses, pose, checkpoint, device, fps, start, end, frames, lines):
    """(time_s, people) of up to ``frames`` frames spread over the range (in bursts on a long
    video, :mod:`mtvideo.calibration.frame_sample`), the image of the
    frame with most people, the image size, and the scene's backdrop (with ``lines``, grey
    copies of a few frames spread over the range: the scene-lines cue reads their median)."""
    from mtvideo.calibration.frame_sample import sample_indices
    from mtvideo.calibration.scene_lines import Backdrop
    from mtvideo.cli.console import progress_bar
    from mtvideo.video import open_video

    with open_video(video, fps=fps, start_s=start, end_s=end) as reader:
        expected = max(1, reader.expected_frames())
        size = reader.size
        backdrop = Backdrop(expected)

        def keep_grey(i: int, image) -> None:
            if lines:
                backdrop.offer(i, image)

        if poses is not None:
            sample = _poses_in_range(poses, reader.fps, start, end, frames)
            want = max(sample, key=lambda s: len(s[1]))[2]
            image = None
            for i, frame in enumerate(reader):
                keep_grey(i, frame.image)
                if frame.index <= want or image is None:
                    image = frame.image
                if frame.index >= want and (not lines or backdrop.full):
                    break
            if image is None:
                raise InputError("no frames in the selected time range", video)
            return [(t, p) for t, p, _ in sample], image, size, backdrop
        from mtvideo.pose.select import select_estimator

        selection = select_estimator(pose, device=device, checkpoint=checkpoint)
        wanted = set(sample_indices(expected, frames, reader.fps).tolist())
        out, best_image, best_n = [], None, -1
        with progress_bar(transient=True) as bar:
            task = bar.add_task(f"poses ({selection.name})", total=len(wanted))
            for i, frame in enumerate(reader):
                keep_grey(i, frame.image)
                if i not in wanted:
                    continue
                people = selection.estimator(frame.image)
                out.append((frame.time_s, people))
                if len(people) > best_n:
                    best_image, best_n = frame.image, len(people)
                bar.advance(task)
        if best_image is None:
            raise InputError("no frames in the selected time range", video)
        return out, best_image, size, backdrop


def _poses_in_range(poses: Path, rate: float, start, end, frames: int) -> list:
    """(time_s, people, index) of up to ``frames`` frames of a poses file spread over the
    range, as :func:`_people_sample` takes them."""
    from mtvideo.calibration.frame_sample import sample_indices
    from mtvideo.pose.jsonio import read_poses

    lo = -math.inf if start is None else start
    hi = math.inf if end is None else end
    sample = []
    for f in read_poses(poses):
        t = f.time_s if f.time_s is not None else f.index / rate
        if lo <= t < hi:
            sample.append((t, f.people, f.index))
    if not sample:
        raise InputError("no frames of the poses file lie in the selected range", poses)
    return [sample[i] for i in sample_indices(len(sample), frames, rate)]


def _fmt(value, std, digits: int) -> tuple[str, str]:
    if value is None:
        return "unknown", ""
    return f"{value:.{digits}f}", ("" if std is None else f"± {std:.{digits}f}")


def _people_table(result):
    from rich.table import Table

    d = result.describe()
    title = "self-calibration" + ("" if result.ok else " (not usable)")
    table = Table(title=title, title_justify="left")
    for col in ("quantity", "estimate", "± std", "68 % interval"):
        table.add_column(col, justify="left" if col == "quantity" else "right")
    for key, name, digits in (
        ("hfov_deg", "horizontal FOV (°)", 1),
        ("focal_px", "focal (px)", 0),
        ("height_m", "height (m)", 2),
        ("pitch_deg", "pitch down (°)", 1),
        ("roll_deg", "roll (°)", 1),
        ("k1", "lens k1 (radial distortion)", 3),
    ):
        value, std = _fmt(d.get(key), d.get(f"{key}_std"), digits)
        iv = d.get(f"{key}_68")
        interval = (
            "" if iv is None or d.get(key) is None else f"{iv[0]:.{digits}f} – {iv[1]:.{digits}f}"
        )
        table.add_row(name, value, std, interval)
    table.caption = (
        f"{d['n_people']} people, {d['n_observations']} observations in {d['n_frames']} frames; "
        f"stature prior {d['stature_prior_m']['mean']:.2f} ± {d['stature_prior_m']['sd']:.2f} m"
        + ("" if d["rms_reprojection_px"] is None else f"; RMS {d['rms_reprojection_px']:.1f} px")
    )
    return table


def _points_table(result):
    from rich.table import Table

    d = result.describe()
    table = Table(title="calibration from ground points", title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for name, value in (
        ("focal (px)", f"{d['focal_px']:.1f} ({d['focal_source']})"),
        ("height (m)", f"{d['height_m']:.3f}"),
        ("pitch down (°)", f"{d['pitch_deg']:.2f}"),
        ("roll (°)", f"{d['roll_deg']:.2f}"),
        ("reprojection RMS (px)", f"{d['reprojection_rms_px']:.2f}"),
        ("reprojection max (px)", f"{d['reprojection_max_px']:.2f}"),
    ):
        table.add_row(name, value)
    table.caption = f"{d['n_points']} ground points"
    return table


def register(app: typer.Typer) -> None:
    """Add ``calibrate`` to ``app``."""
    app.command()(calibrate)
