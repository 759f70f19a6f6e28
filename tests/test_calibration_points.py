"""``--points``: the example clip's ground points (from its ground truth) against its camera."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.calibration import simple_pose_of
from mtvideo.calibration.points import calibrate_from_points, read_points
from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.errors import InputError

runner = CliRunner()


@pytest.fixture(scope="module")
def truth(example_camera) -> Camera:
    return Camera.from_file(example_camera)


@pytest.fixture(scope="module")
def points(example_clip) -> np.ndarray:
    return read_points(example_clip.with_name("campus_walk.points.csv"))


def test_points_file_holds_ground_truth_rows(points, shared_data):
    gt = np.loadtxt(shared_data / "clips" / "campus_walk.gt.txt", delimiter=",")
    bottom = np.c_[gt[:, 2] + gt[:, 4] / 2, gt[:, 3] + gt[:, 5], gt[:, 7], gt[:, 8]]
    assert 4 <= len(points) <= 6
    for row in points:
        assert np.abs(bottom - row).max(axis=1).min() < 1e-3


@pytest.mark.parametrize("n", [4, 5, 6])
@pytest.mark.parametrize("with_k", [True, False])
def test_points_recover_the_camera(points, truth, n, with_k):
    K, dist = (truth.K, truth.dist) if with_k else (None, None)
    res = calibrate_from_points(points[:n], (768, 576), K, dist)
    assert np.linalg.norm(res.camera.center_world - truth.center_world) < 0.3
    assert abs(simple_pose_of(res.camera)[1] - simple_pose_of(truth)[1]) < 1.0
    assert res.rms_px < 1.0
    if not with_k:
        assert res.camera.K[0, 0] == pytest.approx(truth.K[0, 0], rel=0.03)


def test_cli_points_writes_a_full_pose_camera_file(example_clip, example_camera, tmp_path):
    out = tmp_path / "cam.json"
    args = ["calibrate", str(example_clip), "-o", str(out), "--camera", str(example_camera),
            "--points", str(example_clip.with_name("campus_walk.points.csv"))]  # fmt: skip
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "reprojection RMS" in result.stdout
    cam = Camera.from_file(out, (768, 576))
    truth = Camera.from_file(example_camera)
    assert np.linalg.norm(cam.center_world - truth.center_world) < 0.3
    data = json.loads(out.read_text())
    assert data["source"].startswith("points")
    png = tmp_path / "campus_walk.calibration.png"
    assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("u,v,x_m,y_m\n1,2,3,4\n5,6,7,8\n9,10,11,12\n", "at least 4"),
        ("1,2,3,4\n5,6,7\n", "line 2"),
        ("1,2,3,4\n5,x,7,8\n9,9,9,9\n1,1,1,2\n", "line 2: u,v,x_m,y_m must be numbers"),
        ("1,2,0,0\n5,6,1,1\n9,10,2,2\n1,1,3,3\n", "on one line"),
    ],
)
def test_bad_points_files(tmp_path, text, message):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        read_points(path)


def test_cli_bad_points_file_is_one_line_exit_2(example_clip, tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("1,2,3,4\n")
    args = ["calibrate", str(example_clip), "-o", str(tmp_path / "c.json"), "--points", str(path)]
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 2
    assert "p.csv" in result.output and "at least 4" in result.output
    assert "Traceback" not in result.output
