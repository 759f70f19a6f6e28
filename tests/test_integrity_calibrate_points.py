"""Issue 26, part A, point 5: ``calibrate --points`` refuses fits that cannot be a measured
camera, in one line naming the worst point, exit 2, and writes nothing. The cases are the example
clip's real ground points (from its ground truth) with one typical mistake each; before the fix
every one was written as a camera file with exit 0."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.calibration.points import read_points
from mtvideo.cli import app

runner = CliRunner()


@pytest.fixture(scope="module")
def points(example_clip) -> np.ndarray:
    return read_points(example_clip.with_name("campus_walk.points.csv"))


def _calibrate(example_clip, tmp_path, pts: np.ndarray):
    path = tmp_path / "p.csv"
    path.write_text("u,v,x_m,y_m\n" + "".join(",".join(f"{c:g}" for c in r) + "\n" for r in pts))
    out = tmp_path / "cam.json"
    args = ["calibrate", str(example_clip), "-o", str(out), "--points", str(path)]
    result = runner.invoke(app, args, terminal_width=300)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert "Traceback" not in result.output
    return result, lines, path, out


def test_a_point_outside_the_image_is_refused(example_clip, tmp_path, points):
    bad = points.copy()
    bad[3, :2] = (5000.0, 5000.0)
    result, lines, path, out = _calibrate(example_clip, tmp_path, bad)
    assert result.exit_code == 2, result.output
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: {path}: point 4 (u=5000, v=5000,")
    assert "outside the 768x576 image" in lines[0]
    assert not out.exists() and not (tmp_path / "campus_walk.calibration.png").exists()


def test_mirrored_y_is_refused_as_a_camera_below_the_ground(example_clip, tmp_path, points):
    result, lines, _, out = _calibrate(example_clip, tmp_path, points * [1, 1, 1, -1])
    assert result.exit_code == 2, result.output
    assert len(lines) == 1, result.stderr
    assert "below the ground" in lines[0] and "mirrored" in lines[0] and "worst point" in lines[0]
    assert not out.exists()


def test_a_sign_typo_is_refused_by_its_reprojection_error(example_clip, tmp_path, points):
    bad = points.copy()
    bad[2, 2] *= -1  # x_m 4.4566 typed as -4.4566: 55 px RMS
    result, lines, _, out = _calibrate(example_clip, tmp_path, bad)
    assert result.exit_code == 2, result.output
    assert len(lines) == 1, result.stderr
    assert "px RMS (at most 3 px are accepted); worst point 3 (u=644.51" in lines[0]
    assert not out.exists()


def test_the_measured_points_still_pass(example_clip, tmp_path, points):
    result, _, _, out = _calibrate(example_clip, tmp_path, points)
    assert result.exit_code == 0, result.output
    assert out.is_file()
