"""Evaluation commands a user can run on their own ground truth:
``evaluate-trajectories`` (a ``process`` output against 3D MOTChallenge ground truth) and
``evaluate-predictor`` (predictors on ETH/UCY-style trajectories from true positions)."""

from __future__ import annotations

import json
import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from mtvideo.cli.console import console, err_console


class PredictorChoice(StrEnum):
    mt = "mt"
    cv = "cv"
    kalman = "kalman"
    all = "all"


def _print_json(obj: dict) -> None:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    typer.echo(json.dumps(clean(obj), indent=2))


#: the arguments and options that the commands scoring a run against 3D ground truth share
TracksArg = Annotated[Path, typer.Argument(help="<stem>.tracks.csv written by `mtvideo process`.")]
GroundTruthArg = Annotated[
    Path, typer.Argument(help="3D MOTChallenge ground truth (frame, id, box, conf, x, y, z).")
]
StartFrameOpt = Annotated[
    int,
    typer.Option(
        min=0,
        help="Sequence frame (0-based) of the clip's first frame: GT frame = clip frame + 1 + N.",
    ),
]
FpsOpt = Annotated[
    float | None,
    typer.Option(min=0.001, help="Frame rate (default: the run's summary, else the CSV)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]


def evaluate_trajectories_command(
    tracks: TracksArg,
    ground_truth: GroundTruthArg,
    start_frame: StartFrameOpt = 0,
    fps: FpsOpt = None,
    camera_truth: Annotated[
        Path | None,
        typer.Option(
            help="The true camera (JSON as for --camera): GT distances, and the GT "
            "moved into a self-calibrated run's camera-centred frame."
        ),
    ] = None,
    json_out: JsonOpt = False,
) -> None:
    """Recall, BEV and distance error, uncertainty coverage, prediction vs constant velocity and
    Kalman on the same own tracks, and HOTA/IDF1 of a `process` output."""
    from mtvideo.camera import Camera
    from mtvideo.evaluation.gt3d import read_gt3d
    from mtvideo.evaluation.report import trajectory_tables
    from mtvideo.evaluation.tracks_csv import read_tracks_csv
    from mtvideo.evaluation.trajectories import evaluate_trajectories

    rows = read_tracks_csv(tracks)
    gt = read_gt3d(ground_truth)
    cam = Camera.from_file(camera_truth) if camera_truth is not None else None
    res = evaluate_trajectories(rows, gt, start_frame=start_frame, fps=fps, camera_truth=cam)
    if res["warning"]:
        err_console.print(f"warning: {res['warning']}", markup=False)
    if json_out:
        _print_json(res)
        return
    for table in trajectory_tables(res):
        console.print(table)
    console.print(res["coverage"]["definition"])


def evaluate_predictor_command(
    trajectories: Annotated[
        Path, typer.Argument(help="ETH/UCY file: frame, ped, x, y (tab-separated, 0.4 s a step).")
    ],
    predictor: Annotated[
        PredictorChoice, typer.Option(help="Which predictor(s) to score.")
    ] = PredictorChoice.all,
    noise_sigma: Annotated[
        float, typer.Option(min=0.0, help="Gaussian noise (m, per axis) on the observed steps.")
    ] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of the noise.")] = 0,
    model: Annotated[
        Path | None, typer.Option(help="MonoTransmotion checkpoint for mt (default: shipped).")
    ] = None,
    json_out: JsonOpt = False,
) -> None:
    """ADE/FDE of predictors from true positions on every 4 + 6 window at 2 Hz."""
    import torch

    from mtvideo.evaluation.predictor import PREDICTORS, evaluate_predictors, trajectory_windows
    from mtvideo.evaluation.report import predictor_table

    torch.set_num_threads(1)
    names = PREDICTORS if predictor is PredictorChoice.all else (predictor.value,)
    windows = trajectory_windows(trajectories)
    mt = None
    if "mt" in names:
        from mtvideo.model import load_model

        mt = load_model(model)
    res = evaluate_predictors(windows, names, noise_sigma=noise_sigma, seed=seed, model=mt)
    if json_out:
        _print_json(res)
        return
    noise = (
        f", noise σ {noise_sigma:g} m on the observed steps (seed {seed})" if noise_sigma else ""
    )
    console.print(predictor_table(res, f"{trajectories} (4 observed + 6 predicted at 2 Hz{noise})"))


def evaluate_zones_command(
    zones: Annotated[Path, typer.Argument(help="The zones file (as for `process --zones`).")],
    tracks: TracksArg,
    ground_truth: GroundTruthArg,
    start_frame: StartFrameOpt = 0,
    fps: FpsOpt = None,
    camera_truth: Annotated[
        Path | None,
        typer.Option(
            help="The true camera (JSON as for --camera), which places the pixel shapes for "
            "the ground truth (default: the run's camera, right for a calibrated run)."
        ),
    ] = None,
    json_out: JsonOpt = False,
) -> None:
    """Line crossings per direction, zone entries, exits and dwell of a `process` output next
    to the same counts from the ground truth's positions, by the same rules."""
    from mtvideo.camera import Camera
    from mtvideo.evaluation.gt3d import read_gt3d
    from mtvideo.evaluation.tracks_csv import read_tracks_csv
    from mtvideo.evaluation.zones import evaluate_zones, zone_tables
    from mtvideo.zones.model import read_zones

    shapes = read_zones(zones)
    rows = read_tracks_csv(tracks)
    gt = read_gt3d(ground_truth)
    cam = Camera.from_file(camera_truth) if camera_truth is not None else None
    res = evaluate_zones(shapes, rows, gt, start_frame=start_frame, fps=fps, camera_truth=cam)
    if json_out:
        _print_json(res)
        return
    for table in zone_tables(res):
        console.print(table)


def register(app: typer.Typer) -> None:
    """Add this stage's commands to ``app``."""
    app.command("evaluate-trajectories")(evaluate_trajectories_command)
    app.command("evaluate-zones")(evaluate_zones_command)
    app.command("evaluate-predictor")(evaluate_predictor_command)
