"""The ``track`` and ``evaluate-tracks`` commands, and bad input files."""

from __future__ import annotations

import dataclasses
import sys

import pytest
import typer
from typer.testing import CliRunner

from mtvideo.cli.app import app, main
from mtvideo.errors import InputError
from mtvideo.tracking import TrackerConfig
from mtvideo.tracking.mot_io import read_mot

runner = CliRunner()


def test_help():
    for command in ("track", "evaluate-tracks"):
        result = runner.invoke(app, [command, "--help"])
        assert result.exit_code == 0, result.output
    assert "--no-appearance" in runner.invoke(app, ["track", "--help"]).output


def test_options_cover_the_config():
    command = typer.main.get_command(app).commands["track"]
    params = {p.name: p for p in command.params}
    defaults = TrackerConfig()
    for field in dataclasses.fields(TrackerConfig):
        if field.name.startswith("cmc_"):
            continue  # internal knobs of the camera-motion estimate
        assert field.name in params, field.name
        assert params[field.name].default == getattr(defaults, field.name), field.name


def test_track_then_evaluate(shared_data, tmp_path):
    folder = shared_data / "mot" / "TUD-Campus"
    out = tmp_path / "tracks.txt"
    result = runner.invoke(
        app, ["track", str(folder / "det.txt"), "-o", str(out), "--no-adaptive-weighting"]
    )
    assert result.exit_code == 0, result.output
    assert read_mot(out, "tracks").num_frames == 71
    result = runner.invoke(app, ["evaluate-tracks", str(out), str(folder / "gt.txt")])
    assert result.exit_code == 0, result.output
    for word in ("HOTA", "MOTA", "IDF1", "IDSW", "49.8"):
        assert word in result.output


def test_refuses_to_overwrite(shared_data, tmp_path):
    out = tmp_path / "tracks.txt"
    out.write_text("keep me")
    det = shared_data / "mot" / "TUD-Campus" / "det.txt"
    result = runner.invoke(app, ["track", str(det), "-o", str(out)])
    assert result.exit_code == 2
    assert out.read_text() == "keep me"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("1,-1,10,10,20,40,0.9\n1,-1,10,x,20,40,0.9\n", "line 2: not a number"),
        ("1,-1,10,10,20,40,0.9\n2,-1,10,10\n", "line 2: expected at least 7"),
        ("2,-1,10,10,20,40,0.9\n1,-1,10,10,20,40,0.9\n", "line 2: frame 1 after frame 2"),
        ("0,-1,10,10,20,40,0.9\n", "line 1: frame must be an integer"),
        ("1,-1,10,10,-20,40,0.9\n", "line 1: negative box"),
        ("", "file is empty"),
        ("\n\n", "file is empty"),
    ],
)
def test_bad_detection_files(tmp_path, content, message):
    det = tmp_path / "det.txt"
    det.write_text(content)
    with pytest.raises(InputError, match=message) as info:
        read_mot(det)
    assert str(det) in str(info.value)
    assert "\n" not in str(info.value)


def test_cli_error_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    det = tmp_path / "det.txt"
    det.write_text("1,-1,10,10,20,40,0.9\n1,-1,10,oops,20,40,0.9\n")
    monkeypatch.setattr(sys, "argv", ["mtvideo", "track", str(det), "-o", str(tmp_path / "t.txt")])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "det.txt" in err and "line 2" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "t.txt").exists()


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_mot(tmp_path / "nope.txt")


def test_track_with_video(tmp_path):
    """--video: appearance and camera motion run on the frames; provenance is written."""
    import cv2
    import numpy as np

    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (160, 120))
    rng = np.random.default_rng(0)
    background = (rng.random((120, 160, 3)) * 255).astype(np.uint8)
    lines = []
    for f in range(1, 13):
        img = background.copy()
        x = 20 + 5 * f
        cv2.rectangle(img, (x, 30), (x + 20, 90), (0, 0, 220), -1)
        writer.write(img)
        lines.append(f"{f},-1,{x},30,20,60,0.9,-1,-1,-1")
    writer.release()
    det = tmp_path / "det.txt"
    det.write_text("\n".join(lines) + "\n")
    out = tmp_path / "tracks.txt"
    result = runner.invoke(app, ["track", str(det), "-o", str(out), "--video", str(video)])
    assert result.exit_code == 0, result.output
    tracks = read_mot(out, "tracks")
    assert set(tracks.ids.tolist()) == {1} and len(tracks) == 12
    import json

    meta = json.loads((tmp_path / "tracks.txt.json").read_text())
    assert meta["settings"]["appearance"] and meta["settings"]["cmc"]
    assert meta["fps"] == pytest.approx(10.0)
    missing = runner.invoke(
        app, ["track", str(det), "-o", str(tmp_path / "t2.txt"), "--video", "nope.mp4"]
    )
    assert missing.exit_code == 2


def test_ground_truth_sorted_by_id_and_empty_tracks(tmp_path):
    from mtvideo.tracking.metrics import evaluate_files

    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,0,0,10,30,1,-1,-1\n2,1,2,0,10,30,1,-1,-1\n1,2,50,0,10,30,1,-1,-1\n")
    assert read_mot(gt, "ground-truth", ordered=False).frames.tolist() == [1, 1, 2]
    with pytest.raises(InputError, match="frame 1 after frame 2"):
        read_mot(gt)
    tracks = tmp_path / "tracks.txt"
    tracks.write_text("")
    scores = evaluate_files(tracks, gt)
    assert scores.mota == 0.0 and scores.id_switches == 0
    tracks.write_text("1,7,0,0,10,30,1,-1,-1,-1\n2,7,2,0,10,30,1,-1,-1,-1\n1,8,50,0,10,30,1\n")
    perfect = evaluate_files(tracks, gt)
    assert perfect.mota == pytest.approx(100.0) and perfect.idf1 == pytest.approx(100.0)


def test_tracks_container_filters():
    import numpy as np

    from mtvideo.tracking import Tracks

    t = Tracks(np.array([1, 2, 3]), np.arange(12.0).reshape(3, 4), np.ones(3), np.array([2, 0, 1]))
    sub = t[t.ids > 1]
    assert isinstance(sub, Tracks) and sub.ids.tolist() == [2, 3] and sub.boxes.shape == (2, 4)
    assert len(Tracks.empty()) == 0
    with pytest.raises(ValueError, match="must agree"):
        Tracks(np.array([1, 2]), np.zeros((3, 4)), np.ones(2), np.zeros(2))


def test_track_video_frames_are_the_pipelines_rgb_images(example_clip):
    """``track --video`` decodes through mtvideo.video: the same RGB images OpenCV decodes (the
    former decoder here), in order, and the header's frame rate."""
    import cv2
    import numpy as np

    from mtvideo.tracking.run import _video_frames

    frames, fps = _video_frames(example_clip)
    assert fps == pytest.approx(7.0)
    cap = cv2.VideoCapture(str(example_clip))
    try:
        for _ in range(10):
            ok, bgr = cap.read()
            assert ok
            np.testing.assert_array_equal(next(frames), cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    finally:
        cap.release()


def test_track_options_reach_the_tracker_settings(tmp_path):
    """Each option (declared once in cli/tracking.TRACKER_OPTIONS) sets its TrackerConfig field;
    the others keep TrackerConfig's defaults; without --video appearance and CMC are off."""
    import dataclasses
    import json

    det = tmp_path / "det.txt"
    det.write_text("".join(f"{f},-1,{10 + 3 * f},10,20,40,0.9\n" for f in range(1, 9)))
    out = tmp_path / "t.txt"
    options = ["--det-thresh", "0.5", "--max-age-s", "2", "--no-oru", "--inertia", "0.1"]
    result = runner.invoke(app, ["track", str(det), "-o", str(out), *options])
    assert result.exit_code == 0, result.output
    settings = json.loads((tmp_path / "t.txt.json").read_text())["settings"]
    want = dataclasses.replace(
        TrackerConfig(),
        det_thresh=0.5,
        max_age_s=2.0,
        oru=False,
        inertia=0.1,
        appearance=False,
        cmc=False,
    )
    assert settings == dataclasses.asdict(want)
