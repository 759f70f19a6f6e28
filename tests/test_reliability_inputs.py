"""Issue 13, items 3 and 4: bad options and files are refused in one line naming the option, file
or key (exit 2, also for a device this machine lacks), before any model loads; nothing is accepted
silently. Every case here printed a traceback or ran to the end on the code before the fix."""

from __future__ import annotations

import json
import logging

import pytest
from cli_errors import one_error_line
from typer.testing import CliRunner

from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.pipeline.settings import CameraSettings, ProcessSettings

runner = CliRunner()

K = [[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]]
LEVEL_R = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]


def _process(example_clip, tmp_path, *args: str):
    """A short run (the first 0.3 s, small YOLO input): on the old code the accepted cases ran."""
    out = tmp_path / "out"
    result = runner.invoke(
        app,
        ["-q", "process", str(example_clip), "-o", str(out), "--pose", "yolo", "--imgsz", "320",
         "--end", "0.3", "--no-video", *args],
        terminal_width=200,
    )  # fmt: skip
    return result, out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--start", "nan"], "--start must be a finite number"),
        (["--start", "inf"], "--start must be a finite number"),
        (["--start", "-1"], "--start must be >= 0"),
        (["--start", "0.2", "--end", "0.2"], "--end (0.2) must be after --start (0.2)"),
        (["--end", "nan"], "--end must be a finite number"),
        (["--end", "-3"], "--end must be > 0"),
        (["--fps", "nan"], "--fps must be a positive number"),
        (["--jobs", "0"], "--jobs must be at least 1"),
        (["--jobs", "-2"], "--jobs must be at least 1"),
        (["--height", "-1"], "--height must be > 0"),
        (["--height", "0"], "--height must be > 0"),
        (["--device", "tpu"], "--device must be cpu, cuda, cuda:N or auto, got 'tpu'"),
    ],
)
def test_process_refuses_bad_options(example_clip, tmp_path, args, needle):
    result, out = _process(example_clip, tmp_path, *args)
    assert result.exit_code == 2, result.output
    assert needle in one_error_line(result)
    assert not out.exists() or list(out.iterdir()) == []


def test_process_device_cuda_without_gpu(example_clip, tmp_path, monkeypatch):
    """The answer `mtvideo poses` gives (one shared check), not torch's driver traceback."""
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    result, out = _process(example_clip, tmp_path, "--device", "cuda")
    assert result.exit_code == 2, result.output  # a usage error (issue 26)
    line = one_error_line(result)
    assert "--device cuda: CUDA is not available here; use --device cpu or auto" in line
    assert not out.exists() or list(out.iterdir()) == []


def test_batch_refuses_bad_jobs_before_discovery(example_clip, tmp_path):
    result = runner.invoke(app, ["process", str(example_clip.parent), "-o", str(tmp_path / "o"),
                                 "--jobs", "0"], terminal_width=200)  # fmt: skip
    assert result.exit_code == 2
    assert "--jobs must be at least 1" in one_error_line(result)


def test_python_api_refuses_what_the_cli_refuses():
    with pytest.raises(InputError, match="--height must be > 0"):
        ProcessSettings(camera=CameraSettings(height_m=-1.0))
    with pytest.raises(InputError, match="--start must be a finite number"):
        ProcessSettings(start_s=float("nan"))
    with pytest.raises(InputError, match="--height must be > 0"):
        Camera.default((640, 480), height_m=-1.0)
    from mtvideo.batch import run_batch

    with pytest.raises(InputError, match="--jobs"):
        run_batch([], ".", ProcessSettings(), jobs=0)


def test_height_is_not_checked_when_a_camera_file_gives_it(tmp_path):
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"K": K, "height_m": 3.0}))
    assert CameraSettings(file=cam, height_m=-1.0).file == cam


# -- camera files ---------------------------------------------------------------------------


@pytest.mark.parametrize("z", [-1.5, 0.0])
def test_camera_centre_below_ground_is_refused(tmp_path, z):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": K, "R_world_from_cam": LEVEL_R,
                                "camera_center_world_m": [0.0, 0.0, z]}))  # fmt: skip
    with pytest.raises(InputError, match=r"key 'camera_center_world_m'.*below the ground") as info:
        Camera.from_file(path)
    assert str(path) in str(info.value)


def test_camera_centre_above_ground_is_accepted(tmp_path):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": K, "R_world_from_cam": LEVEL_R,
                                "camera_center_world_m": [1.0, 2.0, 0.5]}))  # fmt: skip
    assert Camera.from_file(path).height_m == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("extra", "simple_key"),
    [({"height_m": 3.0}, "'height_m'"), ({"pitch_deg": 10.0}, "'pitch_deg'")],
)
def test_camera_with_both_poses_is_refused(tmp_path, extra, simple_key):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": K, "R_world_from_cam": LEVEL_R,
                                "camera_center_world_m": [0.0, 0.0, 2.0], **extra}))  # fmt: skip
    with pytest.raises(InputError, match="both a full pose") as info:
        Camera.from_file(path)
    text = str(info.value)
    assert "'R_world_from_cam'" in text and "'camera_center_world_m'" in text
    assert simple_key in text and str(path) in text


def test_process_refuses_a_camera_below_ground_in_one_line(example_clip, tmp_path):
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({"K": K, "R_world_from_cam": LEVEL_R,
                               "camera_center_world_m": [0.0, 0.0, -2.0]}))  # fmt: skip
    result, _ = _process(example_clip, tmp_path, "--camera", str(cam))
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert str(cam) in line and "'camera_center_world_m'" in line


# -- evaluate-tracks against ground truth of other frames -----------------------------------


def _mot(path, frames, ids=(1,)):
    rows = [f"{f},{i},{10 * i},20,30,60,1,-1,-1,-1" for f in frames for i in ids]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_evaluate_tracks_without_shared_frames_is_refused(tmp_path):
    gt = _mot(tmp_path / "gt.txt", range(1, 151))
    tracks = _mot(tmp_path / "tracks.txt", range(200, 260))
    result = runner.invoke(app, ["evaluate-tracks", str(tracks), str(gt)], terminal_width=200)
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert "share no frame" in line and str(tracks) in line and "HOTA" not in result.stdout


def test_evaluate_tracks_warns_about_a_small_overlap(tmp_path, caplog):
    gt = _mot(tmp_path / "gt.txt", range(1, 151))
    tracks = _mot(tmp_path / "tracks.txt", [1, 2, 3, 400, 401])
    with caplog.at_level(logging.WARNING, logger="mtvideo.tracking.metrics"):
        result = runner.invoke(app, ["evaluate-tracks", str(tracks), str(gt)], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "HOTA" in result.stdout
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("share 3 of 150 frames" in w for w in warnings), warnings


def test_evaluate_tracks_full_overlap_is_quiet(tmp_path, caplog):
    gt = _mot(tmp_path / "gt.txt", range(1, 151))
    tracks = _mot(tmp_path / "tracks.txt", range(1, 151))
    with caplog.at_level(logging.WARNING, logger="mtvideo.tracking.metrics"):
        result = runner.invoke(app, ["evaluate-tracks", str(tracks), str(gt)], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    from mtvideo.tracking.metrics import evaluate_files

    assert evaluate_files(tracks, gt).hota == pytest.approx(100.0)
