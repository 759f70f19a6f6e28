"""``mtvideo poses``: a real run on the example clip, its output read back, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.pose.jsonio import PoseJsonlWriter, read_poses

runner = CliRunner()
FPS = 7.0  # the clip's true rate


@pytest.fixture(scope="session")
def frame100_run(example_clip, tmp_path_factory):
    """``mtvideo poses`` on frames 99–101 with the offline YOLO weights."""
    out = tmp_path_factory.mktemp("poses") / "poses.jsonl"
    args = ["poses", str(example_clip), "-o", str(out), "--pose", "yolo", "--device", "cpu"]
    args += ["--fps", "7", "--start", str(99 / FPS), "--end", str(101.5 / FPS)]
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 0, result.output
    return out, result


def test_help():
    result = runner.invoke(app, ["poses", "--help"], terminal_width=200)
    assert result.exit_code == 0
    for option in ("--output", "--pose", "--device", "--checkpoint", "--imgsz", "--long-edge"):
        assert option in result.stdout


def test_output_round_trips_through_the_importer(frame100_run, tmp_path):
    out, result = frame100_run
    frames = read_poses(out)
    assert [f.index for f in frames] == [99, 100, 101]
    np.testing.assert_allclose([f.time_s for f in frames], np.array([99, 100, 101]) / FPS)
    assert len(frames[1].people) >= 5  # the people counted in test_pose_yolo.py
    total = sum(len(f.people) for f in frames)
    assert f"3 frames, {total} people" in result.stdout
    # what the importer read, written again, gives the same file
    again = tmp_path / "again.jsonl"
    with PoseJsonlWriter(again) as sink:
        for f in frames:
            sink.write(f.index, f.time_s, f.people)
    assert again.read_text() == out.read_text()
    # each line is OpenPifpaf's video JSON: frame + predictions with 51 keypoints, x/y/w/h box
    line = json.loads(out.read_text().splitlines()[1])
    assert set(line) == {"frame", "time_s", "predictions"}
    person = line["predictions"][0]
    assert len(person["keypoints"]) == 51 and len(person["bbox"]) == 4 and 0 < person["score"] <= 1


def test_metadata_records_the_backend(frame100_run):
    out, _ = frame100_run
    meta = json.loads(out.with_name(out.name + ".meta.json").read_text())
    assert meta["pose"]["backend"] == "yolo" and meta["pose"]["requested"] == "yolo"
    assert meta["pose"]["weights"].endswith("yolo11n-pose.pt") and meta["pose"]["version"]
    assert meta["frames"] == 3 and meta["video"]["fps_used"] == FPS


def test_existing_output_is_kept(frame100_run, example_clip):
    out, _ = frame100_run
    before = out.read_bytes()
    result = runner.invoke(app, ["poses", str(example_clip), "-o", str(out), "--pose", "yolo"])
    assert result.exit_code == 2
    assert "output exists; pass --overwrite" in result.output
    assert out.read_bytes() == before


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--pose", "openpifpaf", "--checkpoint", "{tmp}/missing.pkl"],
            "checkpoint file not found",
        ),
        (
            ["--pose", "openpifpaf", "--checkpoint", "{tmp}/junk.pkl"],
            "not an OpenPifpaf checkpoint",
        ),
        (["--pose", "yolo", "--checkpoint", "{tmp}/missing.pt"], "weights file not found"),
        (["--pose", "yolo", "--long-edge", "640"], "not an option of --pose yolo"),
    ],
)
def test_bad_input_is_one_error_line(example_clip, tmp_path, extra, message):
    (tmp_path / "junk.pkl").write_text("not a checkpoint")
    out = tmp_path / "poses.jsonl"
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    args = ["poses", str(example_clip), "-o", str(out), "--end", "0.3", *extra]
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and message in lines[0], result.output
    assert not out.exists()


def test_unknown_backend(example_clip, tmp_path):
    args = ["poses", str(example_clip), "-o", str(tmp_path / "p.jsonl"), "--pose", "foo"]
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 2
    assert "'foo' is not one of auto, openpifpaf, yolo" in result.output


def test_console_script_missing_video(tmp_path):
    missing = tmp_path / "missing.mp4"
    proc = subprocess.run(
        [sys.executable, "-m", "mtvideo", "poses", str(missing), "-o", str(tmp_path / "p.jsonl")],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [f"error: {missing}: video file not found"]


def test_help_defaults_are_the_constructors():
    import inspect

    from mtvideo.pose.openpifpaf_backend import OpenPifpafEstimator
    from mtvideo.pose.yolo_backend import YoloPoseEstimator

    result = runner.invoke(app, ["poses", "--help"], env={"COLUMNS": "300"})
    text = " ".join(result.stdout.split())
    yolo = inspect.signature(YoloPoseEstimator).parameters
    pifpaf = inspect.signature(OpenPifpafEstimator).parameters
    assert f"size in pixels (default {yolo['imgsz'].default})" in text
    assert f"confidence (default {yolo['conf'].default})" in text
    assert f"keypoint threshold (default {pifpaf['keypoint_threshold'].default})" in text
    assert f"instance threshold (default {pifpaf['instance_threshold'].default})" in text
    assert f"(default {pifpaf['checkpoint'].default})" in text
