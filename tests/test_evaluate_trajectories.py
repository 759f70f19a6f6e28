"""``mtvideo evaluate-trajectories``: a tracks CSV scored against the example clip's real 3D
ground truth. The "tool" here is the ground truth itself, written in the CSV layout of
``mtvideo process`` and then degraded in known ways, so every expected number is known."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.evaluation.gt3d import read_gt3d
from mtvideo.evaluation.trajectories import to_self_frame
from mtvideo.outputs import schema

FPS = 7.0
runner = CliRunner()


@pytest.fixture(scope="module")
def gt_path(shared_data) -> Path:
    return shared_data / "clips" / "campus_walk.gt.txt"


@pytest.fixture(scope="module")
def camera_path(example_camera) -> Path:
    return example_camera


def _future(gt, pid: int, t: float, start: int) -> np.ndarray | None:
    frames, xy = gt.person(pid)
    times = (frames - 1 - start) / FPS
    want = t + 0.5 * np.arange(1, 7)
    if want[-1] > times[-1]:
        return None
    return np.stack([np.interp(want, times, xy[:, i]) for i in (0, 1)], -1)


def write_tool_csv(
    path: Path, gt, start: int = 0, frames=None, bev=None, sigma=None, frame_fn=None
) -> int:
    """The GT as a tracks CSV (clip frame = GT frame − 1 − start), perfect predictions
    (moved by ``frame_fn`` into the tool's BEV frame when given)."""
    keep = np.ones(len(gt), bool) if frames is None else np.isin(gt.frames, frames)
    names = [n for n, _ in schema.BASE_COLUMNS]
    xy = gt.xy if bev is None else bev
    rows = []
    for i in np.flatnonzero(keep):
        clip = int(gt.frames[i]) - 1 - start
        t = clip / FPS
        left, top, w, h = gt.boxes[i]
        row = dict.fromkeys(names, "")
        row.update(frame=clip, time_s=t, track_id=int(gt.ids[i]), x1=left, y1=top,
                   x2=left + w, y2=top + h, score=0.9, bev_x_m=xy[i, 0], bev_y_m=xy[i, 1],
                   distance_m=10.0, loc_sigma_m=0.2 if sigma is None else sigma[i],
                   n_obs=4, predicted=0)  # fmt: skip
        fut = _future(gt, int(gt.ids[i]), t, start)
        if fut is not None:
            fut = fut if frame_fn is None else frame_fn(fut)
            row["predicted"] = 1
            for k in range(6):
                row[f"pred{k + 1}_x_m"], row[f"pred{k + 1}_y_m"] = fut[k]
        rows.append(row)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, names)
        w.writeheader()
        w.writerows(rows)
    return len(rows)


def run(*args) -> dict:
    res = runner.invoke(app, ["evaluate-trajectories", *map(str, args), "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_ground_truth_as_tracks_scores_perfectly(tmp_path, gt_path, camera_path):
    gt = read_gt3d(gt_path)
    csv_path = tmp_path / "clip.tracks.csv"
    write_tool_csv(csv_path, gt, frames=np.arange(1, 151))
    r = run(csv_path, gt_path, "--camera-truth", camera_path)
    assert r["frames"]["fps"] == pytest.approx(FPS)
    assert r["recall"] == 1.0 and r["precision"] == 1.0
    assert r["bev_error_m"]["p90"] == pytest.approx(0.0, abs=1e-9)
    assert r["distance_error"]["median_abs_m"] == pytest.approx(0.0, abs=1e-9)
    assert r["coverage"]["bev"] == 1.0
    p = r["prediction"]
    assert p["rows"] > 400
    assert p["tool"]["fde_m"] == pytest.approx(0.0, abs=1e-6)
    # the rule baselines on the true positions (own tracks = the truth here): the issue's
    # "about 0.5 / 1.0 m on this camera" for constant velocity
    assert 0.2 < p["cv"]["ade_m"] < 0.8 and p["cv"]["fde_m"] > p["cv"]["ade_m"]
    assert p["kalman"]["ade_m"] > 0.1
    assert r["tracking"]["HOTA"] > 99.0 and r["tracking"]["IDF1"] > 99.0


def test_bev_error_distance_and_coverage_definition(tmp_path, gt_path, camera_path):
    """Every position 0.3 m off; half the rows with b just above 0.3/ln2, half just below."""
    gt = read_gt3d(gt_path)
    bev = gt.xy + np.array([0.3, 0.0])
    sigma = np.where(np.arange(len(gt)) % 2 == 0, 1.01, 0.99) * 0.3 / math.log(2)
    csv_path = tmp_path / "clip.tracks.csv"
    write_tool_csv(csv_path, gt, bev=bev, sigma=sigma)
    r = run(csv_path, gt_path, "--camera-truth", camera_path)
    assert r["bev_error_m"]["median"] == pytest.approx(0.3, abs=1e-3)
    assert r["coverage"]["bev"] == pytest.approx(0.5, abs=0.01)
    assert r["coverage"]["median_error_over_b"] == pytest.approx(math.log(2), rel=0.02)
    assert 0 < r["distance_error"]["median_abs_m"] <= 0.3
    # without a camera no distance error
    assert run(csv_path, gt_path)["distance_error"] is None


def test_start_frame_lines_a_cut_clip_up(tmp_path, gt_path):
    gt = read_gt3d(gt_path)
    csv_path = tmp_path / "cut.tracks.csv"
    write_tool_csv(csv_path, gt, start=50, frames=np.arange(51, 121))
    r = run(csv_path, gt_path, "--start-frame", 50)
    assert r["frames"]["clip_frames"] == [0, 69]
    assert r["recall"] == 1.0 and r["bev_error_m"]["median"] == pytest.approx(0.0, abs=1e-9)
    assert r["prediction"]["tool"]["ade_m"] == pytest.approx(0.0, abs=1e-6)
    assert run(csv_path, gt_path)["recall"] < 0.5  # the wrong frames


def test_self_calibrated_run_is_scored_in_the_camera_centred_frame(tmp_path, gt_path, camera_path):
    gt = read_gt3d(gt_path)
    truth = Camera.from_file(camera_path)
    csv_path = tmp_path / "self.tracks.csv"
    to_self = lambda xy: to_self_frame(truth, xy)  # noqa: E731
    write_tool_csv(csv_path, gt, bev=to_self(gt.xy), frame_fn=to_self)
    own = Camera.from_file(camera_path)  # the run's (self-calibrated) camera: camera-centred
    summary = {"input": {"fps_used": FPS}, "counts": {"frames": 152},
               "camera": {**own.describe(), "camera_center_world_m": [0, 0, 7.0657],
                          "source": "self-calibrated from 8 people",
                          "R_world_from_cam": np.eye(3)[[0, 2, 1]].tolist()}}  # fmt: skip
    (tmp_path / "self.summary.json").write_text(json.dumps(summary))
    r = run(csv_path, gt_path, "--camera-truth", camera_path)
    assert r["bev_frame"].startswith("camera-centred")
    assert r["bev_error_m"]["p90"] == pytest.approx(0.0, abs=1e-6)
    assert r["prediction"]["tool"]["ade_m"] == pytest.approx(0.0, abs=1e-6)
    # scored in the world frame instead, the same rows are tens of metres off, and it says so
    world = run(csv_path, gt_path)
    assert world["bev_error_m"]["median"] > 5.0 and "--camera-truth" in world["warning"]
    assert r["warning"] is None


def test_self_frame_follows_the_run_cameras_principal_point(tmp_path, gt_path, camera_path):
    """A self-calibrated camera takes the image centre for its principal point, so its Y axis is
    the true camera's ray through the image centre (this camera's principal point is 60 px to
    the left: 3° of heading), and the score puts the ground truth in that frame."""
    from mtvideo.calibration.geometry import intrinsics

    truth = Camera.from_file(camera_path)
    centre = (384.0, 288.0)
    (ground,), _ = truth.ground_point(np.array([centre]))
    x, y = to_self_frame(truth, ground[None, :2], centre)[0]
    assert x == pytest.approx(0.0, abs=1e-6) and y > 10.0  # on the Y axis, in front
    x_axis, _ = to_self_frame(truth, ground[None, :2])[0]
    assert abs(math.degrees(math.atan2(x_axis, y))) == pytest.approx(3.0, abs=0.3)

    gt = read_gt3d(gt_path)
    to_self = lambda xy: to_self_frame(truth, xy, centre)  # noqa: E731
    csv_path = tmp_path / "self.tracks.csv"
    write_tool_csv(csv_path, gt, bev=to_self(gt.xy), frame_fn=to_self)
    own = Camera(K=intrinsics(1190.0, (768, 576)), R_world_from_cam=np.eye(3)[[0, 2, 1]],
                 center_world=np.array([0, 0, 7.07]), image_size=(768, 576),
                 source="self-calibrated (test)")  # fmt: skip
    summary = {"input": {"fps_used": FPS}, "counts": {"frames": 152}, "camera": own.describe()}
    (tmp_path / "self.summary.json").write_text(json.dumps(summary))
    r = run(csv_path, gt_path, "--camera-truth", camera_path)
    assert r["bev_error_m"]["p90"] == pytest.approx(0.0, abs=1e-6)
    assert r["bev_error_optical_axis_m"]["median"] > 0.8  # 3° at 14–38 m


def test_bad_inputs_are_one_line_errors(tmp_path, gt_path):
    bad = tmp_path / "bad.tracks.csv"
    bad.write_text("frame,track_id\n0,1\n")
    res = runner.invoke(app, ["evaluate-trajectories", str(bad), str(gt_path)])
    assert res.exit_code == 2
    assert "missing column(s)" in res.output and "bad.tracks.csv" in res.output
    assert "Traceback" not in res.output
    good = tmp_path / "ok.tracks.csv"
    write_tool_csv(good, read_gt3d(gt_path))
    two_d = tmp_path / "gt2d.txt"
    two_d.write_text("1,1,10,10,20,40,1\n")
    res = runner.invoke(app, ["evaluate-trajectories", str(good), str(two_d)])
    assert res.exit_code == 2 and "line 1: expected at least 9" in res.output
    assert "no ground positions" in res.output
