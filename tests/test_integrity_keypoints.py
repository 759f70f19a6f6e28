"""Issue 26, part A, point 6: keypoints read from a poses file are range-checked against the
image. A keypoint more than one image size beyond the image's edges refuses the file in one line
naming the file, line, person and keypoint (exit 2): it is a corrupt value or poses of another
video, and before the fix it gave a row 568 km away with ``loc_sigma_m`` = inf and a NumPy
warning. Joints just outside the frame (people cut by its border) are kept."""

from __future__ import annotations

import json
import shutil

import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.pose.jsonio import read_poses


def _edited(short_poses, tmp_path, y: float):
    """The real short poses with one found keypoint of the first person moved to ``y``."""
    lines = short_poses.read_text().splitlines()
    line_no = next(i for i, line in enumerate(lines) if json.loads(line)["predictions"])
    record = json.loads(lines[line_no])
    kps = record["predictions"][0]["keypoints"]
    k = next(j for j in range(17) if kps[3 * j + 2] > 0)
    kps[3 * k + 1] = y
    lines[line_no] = json.dumps(record)
    path = tmp_path / "p.jsonl"
    path.write_text("\n".join(lines) + "\n")
    shutil.copy(short_poses.with_name(short_poses.name + ".meta.json"), f"{path}.meta.json")
    return path, line_no + 1, k


def test_a_keypoint_far_outside_the_image_refuses_the_file(short_poses, tmp_path):
    path, line_no, k = _edited(short_poses, tmp_path, -1e9)
    with pytest.raises(InputError) as err:
        read_poses(path, image_size=(768, 576))
    assert str(err.value).startswith(f"{path}: line {line_no}: person 0: keypoint {k} at (")
    assert "-1e+09) lies far outside the 768x576 image" in str(err.value)
    assert len(read_poses(path)) > 0  # without an image to compare with, it is read


def test_a_keypoint_just_outside_the_image_is_kept(short_poses, tmp_path):
    path, _, _ = _edited(short_poses, tmp_path, -40.0)
    assert read_poses(path, image_size=(768, 576))


def test_process_refuses_it_in_one_line(short_poses, tmp_path, example_clip):
    path, line_no, k = _edited(short_poses, tmp_path, -1e9)
    out = tmp_path / "out"
    args = ["process", str(example_clip), "--poses", str(path), "--end", "3", "--no-video",
            "--no-self-calibration", "-o", str(out)]  # fmt: skip
    result = CliRunner().invoke(app, args, terminal_width=400)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output
    assert lines[0].startswith(f"error: {path}: line {line_no}: person 0: keypoint {k}")
    assert not out.exists() or not [p for p in out.iterdir() if p.suffix == ".csv"]
