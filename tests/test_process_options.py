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
    assert summary["settings"]["tracker_options"] == {"min_hits": 1, "iou_threshold": 0.2}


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
