"""``mtvideo process`` end to end on the real example clip, with the real offline pose weights and
the shipped MonoTransmotion checkpoint; and every bad input of the issue.

The pose network is the slow part (about 0.3 s a frame), so it runs once on the whole clip through
the real backend; the variants (level default camera, ``--fps`` override) reuse those poses through
``--poses``, which runs every stage after the pose network exactly as before.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.calibration.scene_lines import MIN_VERTICALS
from mtvideo.cli import app
from mtvideo.outputs.schema import BASE_COLUMNS, KEYPOINT_COLUMNS
from mtvideo.video import probe_video

runner = CliRunner()

REQUIRED = [
    "frame", "time_s", "track_id", "x1", "y1", "x2", "y2", "score", "bev_x_m", "bev_y_m",
    "distance_m", "loc_sigma_m", "speed_mps", "heading_deg", "n_obs",
    *[f"pred{k}_{a}_m" for k in range(1, 7) for a in ("x", "y")],
    "closest_pred_m", "closest_pred_s",
]  # fmt: skip


def run(*args: str):
    return runner.invoke(app, list(args), terminal_width=200, catch_exceptions=False)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, example_clip, example_camera):
    """The README demo: the whole clip, real YOLO pose weights, the calibrated camera."""
    out = tmp_path_factory.mktemp("full")
    result = run("process", str(example_clip), "--camera", str(example_camera), "--pose", "yolo",
                 "--output", str(out), "--keypoints")  # fmt: skip
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def poses_file(tmp_path_factory, example_clip):
    out = tmp_path_factory.mktemp("poses") / "poses.jsonl"
    result = run("poses", str(example_clip), "-o", str(out), "--pose", "yolo")
    assert result.exit_code == 0, result.output
    return out


def _tracks(folder: Path) -> pd.DataFrame:
    return pd.read_csv(folder / "campus_walk.tracks.csv")


def test_csv_columns_and_rows(full_run):
    df = _tracks(full_run)
    assert list(df.columns[: len(BASE_COLUMNS)]) == [c for c, _ in BASE_COLUMNS]
    assert set(REQUIRED) <= set(df.columns)
    assert list(df.columns[len(BASE_COLUMNS) :]) == [c for c, _ in KEYPOINT_COLUMNS]
    assert df["frame"].between(0, 149).all()
    np.testing.assert_allclose(df["time_s"], df["frame"] / 7.0, atol=1e-3)
    assert not df.duplicated(["frame", "track_id"]).any()


def test_people_are_tracked(full_run):
    df = _tracks(full_run)
    spans = df.groupby("track_id")["time_s"].agg(lambda t: t.max() - t.min())
    assert (spans > 3.0).sum() >= 4, spans.describe()
    # several people at once most of the time (the clip has 5-8 people in view)
    assert df.groupby("frame").size().median() >= 4


def test_bev_positions_are_plausible(full_run, example_camera):
    df = _tracks(full_run)
    for col in ("bev_x_m", "bev_y_m", "distance_m", "loc_sigma_m"):
        assert np.isfinite(df[col]).all(), col
    assert df["distance_m"].between(5, 60).all(), df["distance_m"].describe()
    cam = json.loads(example_camera.read_text())["camera_center_world_m"]
    ground = np.hypot(df["bev_x_m"] - cam[0], df["bev_y_m"] - cam[1])
    assert ground.between(3, 60).all()
    # people walk: median speed of long tracks between 0.3 and 2.5 m/s
    assert 0.3 < df["speed_mps"].median() < 2.5


def test_predictions_exactly_for_tracks_with_four_steps(full_run):
    df = _tracks(full_run)
    pred_cols = [f"pred{k}_{a}_m" for k in range(1, 7) for a in ("x", "y")]
    with_pred = df[df["n_obs"] == 4]
    without = df[df["n_obs"] < 4]
    assert len(with_pred) > 0.5 * len(df)
    assert (with_pred["predicted"] == 1).all() and (without["predicted"] == 0).all()
    assert np.isfinite(with_pred[pred_cols]).all().all()
    assert without[pred_cols].isna().all().all()
    assert with_pred["closest_pred_s"].isin([0.5, 1.0, 1.5, 2.0, 2.5, 3.0]).all()
    # a walking person moves at most a few metres in 3 s
    step = np.hypot(with_pred["pred6_x_m"] - with_pred["bev_x_m"],
                    with_pred["pred6_y_m"] - with_pred["bev_y_m"])  # fmt: skip
    assert step.median() < 8.0


def test_parquet_matches_csv(full_run):
    csv = _tracks(full_run)
    pq = pd.read_parquet(full_run / "campus_walk.tracks.parquet")
    assert list(pq.columns) == list(csv.columns)
    assert len(pq) == len(csv)
    np.testing.assert_allclose(pq["bev_x_m"], csv["bev_x_m"], atol=1e-3)
    assert pq["pred1_x_m"].isna().sum() == csv["pred1_x_m"].isna().sum()


def test_annotated_video_and_plot(full_run):
    meta = probe_video(full_run / "campus_walk.annotated.mp4")
    assert meta.frame_count == 150 and meta.codec == "h264"
    assert meta.fps_measured == pytest.approx(7.0, rel=1e-3)
    assert (meta.width, meta.height) == (768, 576)
    png = full_run / "campus_walk.bev.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_summary(full_run):
    summary = json.loads((full_run / "campus_walk.summary.json").read_text())
    assert summary["counts"]["frames"] == 150
    assert summary["input"]["frame_count"] == 150 and summary["input"]["width"] == 768
    assert summary["pose"]["backend"] == "yolo"
    assert summary["model"]["localizer"] == "yolo"  # the shipped file's localizer for YOLO
    assert summary["camera"]["pose_known"] is True
    assert set(summary["time_per_frame_s"]) == {"decode", "pose", "track", "model", "render",
                                                 "write"}  # fmt: skip
    assert summary["counts"]["tracks_longer_than_3s"] >= 4
    assert all(math.isfinite(v) for v in summary["time_per_frame_s"].values())


def test_level_default_camera(tmp_path, example_clip, poses_file):
    result = run("process", str(example_clip), "--poses", str(poses_file), "--no-video",
                 "--no-self-calibration", "--output", str(tmp_path))  # fmt: skip
    assert result.exit_code == 0, result.output
    df = _tracks(tmp_path)
    assert np.isfinite(df[["bev_x_m", "bev_y_m", "distance_m"]]).all().all()
    # camera-centred world: everybody in front of the camera (Y > 0)
    assert (df["bev_y_m"] > 0).all()
    assert (df["predicted"] == 1).any()
    summary = json.loads((tmp_path / "campus_walk.summary.json").read_text())
    assert summary["camera"]["pose_known"] is False
    assert not (tmp_path / "campus_walk.annotated.mp4").exists()


@pytest.fixture(scope="module")
def self_calibrated_run(tmp_path_factory, example_clip, poses_file) -> Path:
    """No --camera: the run that most users get, on the clip's real YOLO poses."""
    out = tmp_path_factory.mktemp("selfcal")
    result = run("process", str(example_clip), "--poses", str(poses_file), "--no-video",
                 "--output", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    return out


def test_without_a_camera_file_the_run_self_calibrates(self_calibrated_run):
    """No --camera: the camera comes from the people (reusing the run's own poses), the BEV is
    in the camera-centred frame and the summary records the estimate and its uncertainty."""
    summary = json.loads((self_calibrated_run / "campus_walk.summary.json").read_text())
    camera, calib = summary["camera"], summary["camera"]["self_calibration"]
    assert camera["pose_known"] is True and camera["source"].startswith("self-calibrated")
    assert calib["ok"] is True and calib["n_people"] >= 5
    assert calib["height_m_std"] > 0 and calib["pitch_deg_std"] > 0
    # the spread the ground fusion used: the tilt's, the height's and the focal length's
    used = camera["fusion_uncertainty"]
    assert used["pose_std_deg"] == pytest.approx(calib["pitch_deg_std"], rel=1e-3)
    assert used["height_rel_std"] == pytest.approx(
        calib["height_m_std"] / calib["height_m"], rel=1e-2
    )
    assert used["focal_rel_std"] == pytest.approx(
        calib["focal_px_std"] / calib["focal_px"], rel=1e-2
    )
    df = _tracks(self_calibrated_run)
    assert (df["bev_y_m"] > 0).all() and (df["predicted"] == 1).any()
    # the building's edges in the median of a few frames join the people by default
    assert calib["scene_lines"]["vertical"] >= MIN_VERTICALS, calib["scene_lines"]
    # every analysed frame's people, not a sample of them
    assert calib["n_frames"] == summary["analysis"]["frames"] == 150


@pytest.mark.slow
def test_no_scene_lines_leaves_the_people_alone(tmp_path, example_clip, poses_file):
    """--no-scene-lines: the self-calibration reads the people alone, and the summary has no
    scene-lines entry."""
    result = run("process", str(example_clip), "--poses", str(poses_file), "--no-video",
                 "--no-scene-lines", "--output", str(tmp_path))  # fmt: skip
    assert result.exit_code == 0, result.output
    calib = json.loads((tmp_path / "campus_walk.summary.json").read_text())["camera"][
        "self_calibration"
    ]
    assert calib["ok"] and "scene_lines" not in calib, calib


def test_dev_clip_snapshot_self_calibrated_scores(self_calibrated_run, example_camera, shared_data):
    """Regression snapshot on the development clip, not evidence of accuracy: a choice of the
    no-camera path (feet first under an estimated camera) was first judged on this clip (it has
    since been refitted on the simulator, benchmarks/feet_first.py), so these bounds only catch
    a change that makes today's run worse. The accuracy claims for footage the
    tool has not seen rest on the simulator (docs/calibration.md).

    Snapshot of 2026-12-20, with the scene's vertical edges on by default (a choice made on the
    simulator at the pipeline's analysis rate, docs/calibration.md): BEV error median 2.08 m,
    distance error 7.4 % (7.8 % and 2.24 m from the people alone, 4.4 % from every second frame:
    this clip's nine people pin the field of view down to ± 20 %), and MT's predictor 4 % behind
    constant velocity (2.51 / 2.41 m; the positions' scale error, which a learned predictor
    inherits and constant velocity does not, is most of it). The bounds leave about 10 % over
    that."""
    from mtvideo.camera import Camera
    from mtvideo.evaluation.gt3d import read_gt3d
    from mtvideo.evaluation.tracks_csv import read_tracks_csv
    from mtvideo.evaluation.trajectories import evaluate_trajectories

    gt = read_gt3d(shared_data / "clips" / "campus_walk.gt.txt")
    truth = Camera.from_file(example_camera)
    res = evaluate_trajectories(
        read_tracks_csv(self_calibrated_run / "campus_walk.tracks.csv"), gt, camera_truth=truth,
        tracking=False,
    )  # fmt: skip
    assert res["distance_error"]["median_rel_pct"] <= 8.2, res["distance_error"]
    assert res["bev_error_m"]["median"] <= 2.3, res["bev_error_m"]
    pred = res["prediction"]
    assert pred["tool"]["fde_m"] <= 1.08 * pred["cv"]["fde_m"], pred


def test_fps_override(tmp_path, example_clip, example_camera, poses_file):
    args = ["--poses", str(poses_file), "--fps", "10", "--camera", str(example_camera)]
    result = run("process", str(example_clip), *args, "--output", str(tmp_path), "--end", "6")
    assert result.exit_code == 0, result.output
    df = _tracks(tmp_path)
    np.testing.assert_allclose(df["time_s"], df["frame"] / 10.0, atol=1e-3)
    assert df["frame"].max() == 59
    meta = probe_video(tmp_path / "campus_walk.annotated.mp4")
    assert meta.frame_count == 60 and meta.fps_measured == pytest.approx(10.0, rel=1e-3)


# -- bad input: a one-line error naming the file, non-zero exit, nothing left behind ----------


def _assert_failed_cleanly(result, folder: Path, needle: str) -> None:
    assert result.exit_code != 0
    lines = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and needle in lines[0], result.stderr
    leftovers = [p.name for p in folder.iterdir()] if folder.is_dir() else []
    assert leftovers == [], leftovers


@pytest.mark.parametrize(
    ("kind", "needle"),
    [("empty", "empty file"), ("text", "not a readable video"), ("truncated", "truncated")],
)
def test_bad_video(tmp_path, example_clip, kind, needle):
    src = tmp_path / f"{kind}.mp4"
    if kind == "empty":
        src.write_bytes(b"")
    elif kind == "text":
        src.write_text("not a video at all\n")
    else:
        data = example_clip.read_bytes()
        src.write_bytes(data[: len(data) * 2 // 3])
    out = tmp_path / "out"
    result = run("process", str(src), "--output", str(out))
    _assert_failed_cleanly(result, out, needle)
    assert str(src) in result.stderr


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ({"K": [[1185, 0, 324], [0, 1194, 282], [0, 0, 1]]}, "missing key 'R_world_from_cam'"),
        ({"K": [[1, 0], [0, 1]], "height_m": 7}, "key 'K'"),
        ({"K": [[1185, 0, 324], [0, 1194, 282], [0, 0, 1]], "height_m": "x"}, "key 'height_m'"),
    ],
)
def test_bad_camera_file(tmp_path, example_clip, content, needle):
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps(content))
    out = tmp_path / "out"
    result = run("process", str(example_clip), "--camera", str(cam), "--output", str(out))
    _assert_failed_cleanly(result, out, needle)
    assert str(cam) in result.stderr


def test_unwritable_output_folder(tmp_path, example_clip):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    result = run("process", str(example_clip), "--output", str(blocker / "out"))
    assert result.exit_code != 0
    assert "output folder" in result.stderr and str(blocker) in result.stderr


def test_start_beyond_end(tmp_path, example_clip):
    out = tmp_path / "out"
    result = run("process", str(example_clip), "--start", "30", "--output", str(out))
    _assert_failed_cleanly(result, out, "beyond the end")


def test_failure_mid_run_leaves_nothing(tmp_path, example_clip, poses_file):
    """A poses file that breaks part-way: the run fails, no new file remains and the outputs of
    an earlier good run in the same folder are untouched."""
    lines = poses_file.read_text().splitlines()
    broken = tmp_path / "broken.jsonl"
    broken.write_text("\n".join([*lines[:40], "{not json", *lines[41:]]) + "\n")
    out = tmp_path / "out"
    result = run("process", str(example_clip), "--poses", str(broken), "--output", str(out))
    assert result.exit_code != 0
    assert "line 41" in result.stderr
    assert [p.name for p in out.iterdir()] == []

    good = run("process", str(example_clip), "--poses", str(poses_file), "--no-video",
               "--output", str(out))  # fmt: skip
    assert good.exit_code == 0, good.output
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    result = run("process", str(example_clip), "--poses", str(broken), "--output", str(out))
    assert result.exit_code != 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
