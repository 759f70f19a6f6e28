"""Issue 26, part A, point 4: a simple-pose camera file needs height, pitch and roll. Before the
fix a file without ``pitch_deg`` became a level camera without a word (distances 2.5x too long)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.errors import InputError

K = [[800.0, 0.0, 384.0], [0.0, 800.0, 288.0], [0.0, 0.0, 1.0]]


@pytest.mark.parametrize("missing", ["pitch_deg", "roll_deg"])
def test_a_simple_pose_without_pitch_or_roll_is_refused(tmp_path, missing):
    data = {"K": K, "height_m": 7.0, "pitch_deg": 16.5, "roll_deg": 0.0}
    del data[missing]
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=rf"cam.json: missing key '{missing}'.*\"{missing}\": 0"):
        Camera.from_file(path)


def test_an_explicit_level_camera_is_accepted(tmp_path):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": K, "height_m": 7.0, "pitch_deg": 0, "roll_deg": 0}))
    cam = Camera.from_file(path)
    assert cam.height_m == pytest.approx(7.0)


def test_process_refuses_it_in_one_line_before_work(tmp_path, example_clip):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": K, "height_m": 7.0, "roll_deg": 0.0}))
    out = tmp_path / "out"
    args = ["process", str(example_clip), "--camera", str(path), "-o", str(out), "--no-video"]
    result = CliRunner().invoke(app, args, terminal_width=300)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith(f"error: {path}: missing key 'pitch_deg'")
    assert not out.exists() or not list(out.iterdir())
