"""Issue 26, part A, points 2, 3 and 7: poses made from another video, an output set written by
another input of the same stem and file names too long for their outputs are refused in one line
naming the file, exit 2, before any work (``--force`` overrides the first two). On the code before
the fix the first two ran silently and the third gave an OSError traceback after the pose stage.
"""

from __future__ import annotations

import json
import shutil

from cli_errors import one_error_line
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.pipeline.input_checks import longest_output_name

runner = CliRunner()


def _poses_copy(short_poses, folder):
    """The short poses with their sidecar (it names campus_walk.mp4 and its size)."""
    folder.mkdir(exist_ok=True)
    poses = folder / "p.jsonl"
    shutil.copy(short_poses, poses)
    shutil.copy(short_poses.with_name(short_poses.name + ".meta.json"), f"{poses}.meta.json")
    return poses


def _process(video, poses, out, *extra: str):
    args = ["process", str(video), "--poses", str(poses), "--no-video", "--no-self-calibration"]
    return runner.invoke(app, [*args, "--end", "1", "-o", str(out), *extra], terminal_width=300)


def _sidecar_names(poses, name: str, size_delta: int) -> dict:
    sidecar = poses.with_name(poses.name + ".meta.json")
    meta = json.loads(sidecar.read_text())
    meta["video"]["path"] = f"/videos/{name}"
    meta["video"]["size_bytes"] += size_delta
    sidecar.write_text(json.dumps(meta))
    return meta


def test_poses_from_another_video_are_refused(tmp_path, example_clip, short_poses):
    poses = _poses_copy(short_poses, tmp_path / "poses")
    meta = _sidecar_names(poses, "street.mp4", 5000)
    out = tmp_path / "out"
    result = _process(example_clip, poses, out)
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    size = meta["video"]["size_bytes"]
    assert line.startswith(f"error: {poses}: poses file was made from another video")
    assert f"street.mp4 ({size} bytes), not from campus_walk.mp4" in line and "--force" in line
    assert not out.exists() or not list(out.iterdir())

    forced = _process(example_clip, poses, out, "--force")
    assert forced.exit_code == 0, forced.output
    assert (out / "campus_walk.tracks.csv").is_file()


def test_poses_of_a_video_of_another_size_are_refused(tmp_path, example_clip, short_poses):
    """Same name, one byte more: another file."""
    poses = _poses_copy(short_poses, tmp_path / "poses")
    meta = _sidecar_names(poses, "campus_walk.mp4", 1)
    result = _process(example_clip, poses, tmp_path / "out")
    assert result.exit_code == 2, result.output
    assert f"({meta['video']['size_bytes']} bytes)" in one_error_line(result)


def test_poses_of_a_renamed_copy_are_accepted(tmp_path, example_clip, short_poses):
    poses = _poses_copy(short_poses, tmp_path / "poses")
    copy = tmp_path / "renamed.mp4"
    shutil.copy(example_clip, copy)
    result = _process(copy, poses, tmp_path / "out")
    assert result.exit_code == 0, result.output


def test_another_input_with_the_same_stem_is_refused(tmp_path, example_clip, short_poses):
    poses = _poses_copy(short_poses, tmp_path / "poses")
    mp4, mkv = tmp_path / "in" / "campus_walk.mp4", tmp_path / "in2" / "campus_walk.mkv"
    for path in (mp4, mkv):
        path.parent.mkdir()
        shutil.copy(example_clip, path)
    out = tmp_path / "out"
    assert _process(mp4, poses, out).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    result = _process(mkv, poses, out)
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert str(mkv) in line and "come from another input, campus_walk.mp4" in line
    assert "--force" in line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing replaced

    forced = _process(mkv, poses, out, "--force")
    assert forced.exit_code == 0, forced.output
    manifest = json.loads((out / "campus_walk.manifest.json").read_text())
    assert manifest["input_name"] == "campus_walk.mkv"
    assert _process(mkv, poses, out).exit_code == 0  # its own outputs: no clash


def test_a_name_too_long_is_refused_at_the_start(tmp_path, example_clip, short_poses):
    poses = _poses_copy(short_poses, tmp_path / "poses")
    fits = 255 - longest_output_name("")  # the longest stem whose outputs fit
    long = tmp_path / f"{'v' * (fits + 1)}.mp4"
    shutil.copy(example_clip, long)
    out = tmp_path / "out"
    result = _process(long, poses, out, "--force")
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert "file name too long" in line and f"at most {fits} fit" in line
    assert not out.exists() or not list(out.iterdir())

    longest = tmp_path / f"{'v' * fits}.mp4"  # the longest that fits runs through
    shutil.copy(example_clip, longest)
    ok = _process(longest, poses, out, "--force")
    assert ok.exit_code == 0, ok.output
    assert (out / f"{'v' * fits}.bev.png").is_file()


def test_a_name_too_long_fails_only_its_video_in_a_batch(tmp_path, example_clip, short_poses):
    poses = _poses_copy(short_poses, tmp_path / "poses")
    videos = tmp_path / "videos"
    videos.mkdir()
    shutil.copy(example_clip, videos / "campus_walk.mp4")
    shutil.copy(example_clip, videos / f"{'w' * 240}.mp4")
    out = tmp_path / "out"
    args = ["process", str(videos), "--poses", str(poses), "--no-video", "--jobs", "1"]
    result = runner.invoke(app, [*args, "--no-self-calibration", "--end", "1", "-o", str(out)])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    assert (out / "campus_walk.tracks.csv").is_file()
    report = (out / "batch_report.csv").read_text()
    assert "file name too long" in report


def test_force_reaches_the_videos_of_a_batch(tmp_path, example_clip, short_poses):
    """In a folder run, the refusals ``--force`` overrides are overridden there too: without it
    the poses of another video fail the video, with it the video is done."""
    poses = _poses_copy(short_poses, tmp_path / "poses")
    _sidecar_names(poses, "street.mp4", 5000)
    videos = tmp_path / "videos"
    videos.mkdir()
    shutil.copy(example_clip, videos / "campus_walk.mp4")
    out = tmp_path / "out"
    args = ["process", str(videos), "--poses", str(poses), "--no-video", "--jobs", "1"]
    args += ["--no-self-calibration", "--end", "1", "-o", str(out)]
    refused = runner.invoke(app, args, terminal_width=300)
    assert refused.exit_code == 1, refused.output
    assert "made from another video" in (out / "batch_report.csv").read_text()
    assert not (out / "campus_walk.tracks.csv").exists()

    forced = runner.invoke(app, [*args, "--force"], terminal_width=300)
    assert forced.exit_code == 0, forced.output
    assert (out / "campus_walk.tracks.csv").is_file()
