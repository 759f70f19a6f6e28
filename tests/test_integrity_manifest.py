"""Issue 26, part A, point 1: every input file that decides the outputs is hashed in the manifest,
so an edited poses file, camera file, pose weights or model checkpoint redoes the video instead of
being skipped as up to date. On the code before the fix a truncated ``--poses`` file and swapped
weights at the same path were both reported "up to date" and the old tables kept."""

from __future__ import annotations

import json
import shutil

import pandas as pd
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.io_utils import file_digest
from mtvideo.pipeline.outputs import outputs_current
from mtvideo.pipeline.settings import (
    CameraSettings,
    ModelSettings,
    OutputSettings,
    PoseSettings,
    ProcessSettings,
)
from mtvideo.pose.weights import default_yolo_weights

runner = CliRunner()


def _process(video, poses, out, *extra: str):
    args = ["process", str(video), "--poses", str(poses), "--no-video", "--no-self-calibration"]
    return runner.invoke(app, [*args, "-o", str(out), *extra], catch_exceptions=False)


def test_a_truncated_poses_file_redoes_the_video(tmp_path, example_clip, short_poses):
    poses = tmp_path / "p.jsonl"
    shutil.copy(short_poses, poses)
    out = tmp_path / "out"
    first = _process(example_clip, poses, out, "--end", "3")
    assert first.exit_code == 0, first.output
    rows_before = len(pd.read_csv(out / "campus_walk.tracks.csv"))
    manifest = json.loads((out / "campus_walk.manifest.json").read_text())
    assert manifest["input_files"]["poses"]["sha256"] == file_digest(poses)

    lines = poses.read_text().splitlines(keepends=True)
    poses.write_text("".join(lines[: len(lines) // 2]))
    second = _process(example_clip, poses, out, "--end", "3")
    assert second.exit_code == 0, second.output
    assert "up to date" not in second.output
    rows_after = len(pd.read_csv(out / "campus_walk.tracks.csv"))
    assert rows_after < rows_before
    manifest = json.loads((out / "campus_walk.manifest.json").read_text())
    assert manifest["input_files"]["poses"]["sha256"] == file_digest(poses)

    third = _process(example_clip, poses, out, "--end", "3")
    assert "up to date" in third.output  # unchanged inputs are still skipped


def _committed(video, settings) -> None:
    """A finished output set of ``video`` under ``settings``, through the real pipeline."""
    from mtvideo.pipeline import process_video

    process_video(video, settings)
    assert outputs_current(video, settings) == (True, "complete")


def test_swapped_files_at_the_same_path_redo_the_video(
    tmp_path, example_clip, example_camera, short_poses
):
    """Pose weights, camera file and model checkpoint, each replaced in place."""
    weights = tmp_path / "y.pt"
    shutil.copy(default_yolo_weights(), weights)
    camera = tmp_path / "cam.json"
    shutil.copy(example_camera, camera)
    model = tmp_path / "mt.pt"
    from mtvideo.pipeline.settings import _shipped_model

    shutil.copy(_shipped_model(), model)
    settings = ProcessSettings(
        pose=PoseSettings(backend="yolo", checkpoint=str(weights), imgsz=320),
        camera=CameraSettings(file=camera),
        model=ModelSettings(checkpoint=model),
        output=OutputSettings(dir=tmp_path / "out", video=False, formats=("csv",)),
        end_s=0.3,
    )
    _committed(example_clip, settings)
    manifest = json.loads((tmp_path / "out" / "campus_walk.manifest.json").read_text())
    for name, path in (("pose_weights", weights), ("camera", camera), ("model", model)):
        assert manifest["input_files"][name] == {"path": str(path), "sha256": file_digest(path)}

    original = weights.read_bytes()
    weights.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))  # other weights, same path
    assert outputs_current(example_clip, settings) == (False, "input file pose_weights changed")
    weights.write_bytes(original)
    assert outputs_current(example_clip, settings)[0]

    data = json.loads(camera.read_text())
    data["K"][0][0] += 1.0
    camera.write_text(json.dumps(data))
    assert outputs_current(example_clip, settings) == (False, "input file camera changed")
    shutil.copy(example_camera, camera)

    with open(model, "ab") as fh:
        fh.write(b"\0")
    assert outputs_current(example_clip, settings) == (False, "input file model changed")


def test_input_files_name_each_input(tmp_path, short_poses, example_camera):
    """The poses file replaces the pose weights; the shipped model counts when none is given."""
    settings = ProcessSettings(
        pose=PoseSettings(poses_file=short_poses), camera=CameraSettings(file=example_camera)
    )
    files = settings.input_files()
    assert set(files) == {"poses", "camera", "model"}
    assert settings.input_digests()["poses"] == file_digest(short_poses)
    live = ProcessSettings(pose=PoseSettings(backend="yolo")).input_files()
    assert live["pose_weights"] == default_yolo_weights()
