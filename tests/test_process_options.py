"""Tracker settings reach ``process`` by name, and are recorded; a wrong one is one line."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from mtvideo.cli import app

runner = CliRunner()


def _args(example_clip, short_poses, out, *extra):
    return [
        "process",
        str(example_clip),
        "--poses",
        str(short_poses),
        "--end",
        "3",
        "--no-video",
        "--no-self-calibration",
        "--output",
        str(out),
        *extra,
    ]


def test_tracker_options_reach_the_tracker(tmp_path, example_clip, short_poses):
    out = tmp_path / "out"
    args = _args(
        example_clip,
        short_poses,
        out,
        "--tracker-option",
        "min_hits=1",
        "--tracker-option",
        "iou_threshold=0.2",
    )
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "campus_walk.summary.json").read_text())
    assert summary["tracker"]["min_hits"] == 1 and summary["tracker"]["iou_threshold"] == 0.2
    assert summary["settings"]["tracker"]["options"] == {"min_hits": 1, "iou_threshold": 0.2}
    # the poses file says YOLO made it: the model uses the localizer trained for YOLO
    assert summary["model"]["localizer"] == "yolo"


def test_wrong_tracker_options_are_one_line(tmp_path, example_clip, short_poses):
    for option, needle in (
        ("max_agee=3", "max_agee"),
        ("min_hits=-1", "min_hits"),
        ("det_thresh=0.5", "--det-thresh"),
        ("nothing", "NAME=VALUE"),
    ):
        result = runner.invoke(
            app, _args(example_clip, short_poses, tmp_path / "o", "--tracker-option", option)
        )
        assert result.exit_code == 2, (option, result.output)
        errors = [ln for ln in result.stderr.splitlines() if ln.startswith("error")]
        assert len(errors) == 1 and needle in errors[0], (option, result.stderr)
        assert "Traceback" not in result.output


def test_rule_predictors_replace_the_model(tmp_path, example_clip, short_poses):
    """--predictor cv: every prediction is a straight line of equal 0.5 s steps; kalman: not
    (it smooths the observed velocity), and both differ from the model's."""
    import numpy as np
    import pandas as pd

    preds = {}
    for kind in ("mt", "cv", "kalman"):
        out = tmp_path / kind
        result = runner.invoke(
            app, _args(example_clip, short_poses, out, "--predictor", kind), catch_exceptions=False
        )
        assert result.exit_code == 0, result.output
        rows = pd.read_csv(out / "campus_walk.tracks.csv")
        rows = rows[rows["predicted"] == 1]
        cols = [f"pred{k}_{a}_m" for k in range(1, 7) for a in "xy"]
        preds[kind] = rows[cols].to_numpy().reshape(-1, 6, 2)
        summary = json.loads((out / "campus_walk.summary.json").read_text())
        assert summary["settings"]["model"]["predictor"] == kind
    steps = np.diff(preds["cv"], axis=1)
    assert len(steps) > 10 and np.allclose(steps, steps[:, :1], atol=1e-3)
    kalman_steps = np.diff(preds["kalman"], axis=1)
    assert np.allclose(kalman_steps, kalman_steps[:, :1], atol=1e-3)  # open-loop: straight too
    assert not np.allclose(preds["kalman"], preds["cv"], atol=0.05)
    assert not np.allclose(preds["mt"], preds["cv"], atol=0.05)


def test_a_poses_file_run_loads_the_localizer_of_its_backend_once(short_poses):
    from mtvideo.pipeline import Models, ProcessSettings
    from mtvideo.pipeline.settings import PoseSettings

    models = Models.load(ProcessSettings(pose=PoseSettings(poses_file=short_poses)))
    assert models.mt.metadata == {"localizer": "yolo"}
    assert models.mt_for("yolo") is models.mt and not models._others
