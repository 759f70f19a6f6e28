"""Issue 26, part A, point 10: leftovers of a killed run are removed also when a re-run skips
the video; the self-calibration's warnings in a batch name their video; a CJK file name draws a
BEV title without matplotlib's "findfont" warnings. Each failed on the code before the fix."""

from __future__ import annotations

import logging
import shutil

import av
import numpy as np
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.io_utils import temp_beside

runner = CliRunner()


def test_a_skipped_rerun_removes_the_leftovers_of_a_killed_run(tmp_path, example_clip, short_poses):
    out = tmp_path / "out"
    args = ["process", str(example_clip), "--poses", str(short_poses), "--end", "3",
            "--no-video", "--no-self-calibration", "-o", str(out)]  # fmt: skip
    assert runner.invoke(app, args).exit_code == 0
    # what a SIGKILLed run leaves: the sinks' hidden temporary files, made by the same helper
    suffixes = (".tracks.csv", ".people.parquet", ".bev.png", ".summary.json")
    leftovers = [temp_beside(out / f"campus_walk{s}", s[s.rfind(".") :]) for s in suffixes]
    assert all(p.is_file() for p in leftovers)
    again = runner.invoke(app, args)
    assert again.exit_code == 0 and "up to date" in again.output
    assert not any(p.exists() for p in leftovers)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def _empty_street(path) -> None:
    """A short real H.264 clip with nobody in it: the self-calibration has no one to measure."""
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = 160, 120, "yuv420p"
        image = np.full((120, 160, 3), 90, np.uint8)
        for _ in range(10):
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)


def test_batch_self_calibration_warnings_name_their_video(tmp_path, caplog):
    videos = tmp_path / "videos"
    videos.mkdir()
    _empty_street(videos / "east.mp4")
    shutil.copy(videos / "east.mp4", videos / "west.mp4")
    args = ["process", str(videos), "-o", str(tmp_path / "out"), "--jobs", "1",
            "--pose", "yolo", "--imgsz", "160", "--no-video"]  # fmt: skip
    with caplog.at_level(logging.WARNING):
        result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    selfcal = [r.getMessage() for r in caplog.records if "self-calibration" in r.getMessage()]
    assert len(selfcal) == 2, selfcal
    assert {m.split(":")[0] for m in selfcal} == {"east.mp4", "west.mp4"}


def test_a_cjk_title_draws_without_findfont_warnings(tmp_path, caplog):
    from mtvideo.camera import Camera
    from mtvideo.outputs.plot import plot_bev, title_font

    title = "行人.mp4: 1 tracks"
    with caplog.at_level(logging.DEBUG, logger="matplotlib.font_manager"):
        shown, families = title_font(title)
        path = tmp_path / "bev.png"
        track = {1: np.array([[0.0, 5.0], [1.0, 6.0]])}
        plot_bev(path, track, Camera.default((640, 480)), (640, 480), title=title)
    assert path.read_bytes()[:4] == b"\x89PNG"
    font_warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert font_warnings == []
    # the characters are drawn with a font that has them, or written as escapes
    assert shown.endswith(".mp4: 1 tracks") and families
    assert shown.startswith("行人") or shown.startswith("\\u884c\\u4eba")
