"""A video's outputs are one set: all or nothing, replaced whole, never clashing with others.

Real example-clip frames and real YOLO poses (the first 3 s, through ``--poses``), the shipped
model and the calibration file; failures are injected into the real stages at a given frame.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.io_utils import remove_leftovers, temp_beside
from mtvideo.pipeline import ProcessSettings, process_video
from mtvideo.pipeline.settings import CameraSettings, OutputSettings, PoseSettings

runner = CliRunner()


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture()
def settings(tmp_path, short_poses, example_camera) -> ProcessSettings:
    return ProcessSettings(
        output=OutputSettings(dir=tmp_path / "out"),
        pose=PoseSettings(poses_file=short_poses),
        camera=CameraSettings(file=example_camera),
        end_s=3.0,
    )


def _other_threshold(settings: ProcessSettings) -> ProcessSettings:
    """The same run with another detection threshold: the outputs would differ."""
    return replace(settings, tracker=replace(settings.tracker, det_thresh=0.4))


def _fail_at(n: int, exc: type[BaseException] = RuntimeError):
    """A replacement that calls the original and raises on its ``n``-th call."""
    calls = {"n": 0}

    def wrap(original):
        def patched(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] == n:
                raise exc("injected failure")
            return original(*args, **kwargs)

        return patched

    return wrap


INJECTIONS = {
    "pose": ("mtvideo.pipeline.pose_sources.PosesFileSource.__call__", 5),
    "tracker": ("mtvideo.tracking.registry.DeepOCSortTracker.update", 7),
    "model": ("mtvideo.pipeline.localize.TrajectoryStage.__call__", 9),
    "renderer": ("mtvideo.outputs.render.FrameAnnotator.draw", 11),
    "video_writer": ("mtvideo.video.writer.VideoWriter.write", 12),
    "table_writer": ("mtvideo.outputs.tables.CsvSink.write", 13),
    "bev_plot": ("mtvideo.pipeline.sinks.bev.plot_bev", 1),
    "summary": ("mtvideo.pipeline.sinks.summary._write", 1),
    "manifest": ("mtvideo.pipeline.sinks.manifest.file_digest", 1),
    "report": ("mtvideo.report.video.render_video_report", 1),
}


@pytest.mark.parametrize("stage", sorted(INJECTIONS))
def test_failure_anywhere_leaves_the_earlier_set_untouched(
    settings, monkeypatch, stage, example_clip
):
    first = process_video(example_clip, settings)
    out = settings.output.dir
    assert sorted(first.outputs) == sorted(
        [
            "csv",
            "parquet",
            "people_csv",
            "people_parquet",
            "video",
            "bev",
            "summary",
            "report",
            "manifest",
        ]
    )
    before = _files(out)

    target, n = INJECTIONS[stage]
    module_name, _, attr = target.rpartition(".")
    import importlib

    try:
        owner = importlib.import_module(module_name)
    except ModuleNotFoundError:  # a method: module.Class.method
        mod, _, cls = module_name.rpartition(".")
        owner = getattr(importlib.import_module(mod), cls)
    monkeypatch.setattr(owner, attr, _fail_at(n)(getattr(owner, attr)))
    with pytest.raises(RuntimeError, match="injected failure"):
        process_video(example_clip, _other_threshold(settings))
    assert _files(out) == before  # same files, same bytes, no temporary file left


def test_decode_failure_leaves_the_earlier_set_untouched(settings, monkeypatch, example_clip):
    from mtvideo.video.reader import VideoReader

    process_video(example_clip, settings)
    before = _files(settings.output.dir)
    original = VideoReader.__iter__

    def broken(self):
        for k, frame in enumerate(original(self)):
            if k == 10:
                raise OSError("injected decode failure")
            yield frame

    monkeypatch.setattr(VideoReader, "__iter__", broken)
    with pytest.raises(OSError, match="injected decode failure"):
        process_video(example_clip, _other_threshold(settings))
    assert _files(settings.output.dir) == before


def test_rerun_replaces_the_set_whole(settings, example_clip):
    """A re-run with other formats removes what it does not write; the people table agrees
    with the per-frame table."""
    process_video(example_clip, settings)
    out = settings.output.dir
    assert (out / "campus_walk.tracks.parquet").is_file()
    output = replace(settings.output, formats=("csv",), video=False)
    again = process_video(example_clip, replace(settings, output=output))
    names = {p.name for p in out.iterdir()}
    assert names == {p.name for p in again.outputs.values()}
    assert "campus_walk.tracks.parquet" not in names and "campus_walk.annotated.mp4" not in names
    rows = pd.read_csv(out / "campus_walk.tracks.csv")
    people = pd.read_csv(out / "campus_walk.people.csv")
    assert sorted(people["track_id"]) == sorted(rows["track_id"].unique())
    counts = rows.groupby("track_id").size()
    assert (people.set_index("track_id")["rows"] == counts).all()


def test_leftovers_are_removed_exactly(tmp_path):
    """The clean-up for ``cam1`` never touches what ``cam1.day2`` is writing."""
    mine = temp_beside(tmp_path / "cam1.tracks.csv", ".csv")
    theirs = temp_beside(tmp_path / "cam1.day2.tracks.csv", ".csv")
    remove_leftovers([tmp_path / "cam1.tracks.csv", tmp_path / "cam1.summary.json"])
    assert not mine.exists()
    assert theirs.exists()


def test_single_file_run_removes_leftovers_and_skips_complete(
    tmp_path, short_poses, example_clip, example_camera
):
    out = tmp_path / "out"
    out.mkdir()
    leftover = temp_beside(out / "campus_walk.tracks.csv", ".csv")  # a killed run's
    args = [
        "process",
        str(example_clip),
        "--poses",
        str(short_poses),
        "--camera",
        str(example_camera),
        "--end",
        "3",
        "--no-video",
        "--output",
        str(out),
    ]
    first = runner.invoke(app, args, catch_exceptions=False)
    assert first.exit_code == 0, first.output
    assert not leftover.exists()
    stamp = (out / "campus_walk.summary.json").stat().st_mtime_ns
    second = runner.invoke(app, args, catch_exceptions=False)
    assert second.exit_code == 0, second.output
    assert "up to date" in second.output
    assert (out / "campus_walk.summary.json").stat().st_mtime_ns == stamp
    changed = runner.invoke(app, [*args, "--det-thresh", "0.5"], catch_exceptions=False)
    assert changed.exit_code == 0 and "up to date" not in changed.output
    forced = runner.invoke(app, [*args, "--det-thresh", "0.5", "--force"], catch_exceptions=False)
    assert forced.exit_code == 0 and "up to date" not in forced.output


def test_parallel_batch_of_similar_names(tmp_path, example_clip, short_poses):
    """``cam1.mp4`` and ``cam1.day2.mp4`` in one ``--jobs 2`` batch both complete; the combined
    tables agree with the per-video ones."""
    videos = tmp_path / "videos"
    videos.mkdir()
    for name in ("cam1.mp4", "cam1.day2.mp4"):
        shutil.copy(example_clip, videos / name)
    out = tmp_path / "out"
    args = [
        "process",
        str(videos),
        "--output",
        str(out),
        "--jobs",
        "2",
        "--poses",
        str(short_poses),
        "--end",
        "3",
        "--no-video",
        "--no-self-calibration",
    ]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    report = pd.read_csv(out / "batch_report.csv")
    assert set(report["status"]) == {"done"}
    combined = pd.read_csv(out / "all_tracks.csv")
    for stem in ("cam1", "cam1.day2"):
        own = pd.read_csv(out / f"{stem}.tracks.csv")
        assert (combined["video"] == f"{stem}.mp4").sum() == len(own)
    people = pd.read_csv(out / "all_people.csv")
    assert set(people["video"]) == {"cam1.mp4", "cam1.day2.mp4"}
    # a re-run with CSV only leaves no Parquet table behind, per video or combined
    again = runner.invoke(app, [*args, "--format", "csv"], catch_exceptions=False)
    assert again.exit_code == 0, again.output
    assert not list(out.glob("*.parquet"))


def test_partial_poses_file_is_reported(tmp_path, short_poses, example_clip, caplog):
    """A poses file that covers only some frames: the run says how many have no poses."""
    lines = short_poses.read_text().splitlines()
    partial = tmp_path / "partial.jsonl"
    partial.write_text("\n".join(lines[:10]) + "\n")
    settings = ProcessSettings(
        output=OutputSettings(dir=tmp_path / "out", video=False),
        pose=PoseSettings(poses_file=partial),
        end_s=3.0,
    )
    with caplog.at_level("WARNING"):
        result = process_video(example_clip, settings)
    assert "11 of 21 analysed frames have no poses" in caplog.text
    assert result.summary["pose"]["frames_without_poses"] == 11
    summary = json.loads((tmp_path / "out" / "campus_walk.summary.json").read_text())
    assert summary["pose"]["frames_without_poses"] == 11
