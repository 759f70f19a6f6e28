"""``--analysis-fps``: pose, tracking and the model run on a regular subset of frames; the annotated
MP4 keeps every frame. Real example-clip frames and real YOLO poses (``--poses``)."""

from __future__ import annotations

import json

import av
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.pipeline.process import AnalysisClock
from mtvideo.video import probe_video

runner = CliRunner()


def _run(clip, poses, out, *extra: str):
    args = ["process", str(clip), "--poses", str(poses), "--output", str(out), *extra]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return out


# its self-calibration meets wild solver trials (their exp() overflows): they are rejected in
# silence, not printed to the user as NumPy overflow warnings
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_rate_at_or_above_the_input_changes_nothing(tmp_path, example_clip, short_poses):
    base = ("--end", "3", "--no-video")
    every = _run(example_clip, short_poses, tmp_path / "every", *base, "--analysis-fps", "0")
    for rate in ("7", "30"):
        out = _run(example_clip, short_poses, tmp_path / rate, *base, "--analysis-fps", rate)
        for name in ("campus_walk.tracks.csv", "campus_walk.people.csv"):
            assert (out / name).read_bytes() == (every / name).read_bytes()
    summary = json.loads((tmp_path / "7" / "campus_walk.summary.json").read_text())
    assert summary["analysis"]["every_frame"] is True


@pytest.fixture(scope="module")
def clip_25fps(tmp_path_factory, example_clip):
    """The example clip's first 21 frames, re-timed to 25 fps (as a phone or CCTV records)."""
    path = tmp_path_factory.mktemp("retimed") / "campus_25fps.mp4"
    with av.open(str(example_clip)) as src, av.open(str(path), "w") as dst:
        stream = dst.add_stream("libx264", rate=25)
        stream.width, stream.height, stream.pix_fmt = 768, 576, "yuv420p"
        for k, frame in enumerate(src.decode(video=0)):
            if k == 21:
                break
            image = frame.to_ndarray(format="rgb24")
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                dst.mux(packet)
        for packet in stream.encode(None):
            dst.mux(packet)
    return path


def test_25fps_clip_at_7fps(tmp_path, clip_25fps, short_poses):
    # the poses are the source clip's (its sidecar names campus_walk.mp4): --force takes them
    out = _run(clip_25fps, short_poses, tmp_path / "out", "--analysis-fps", "7", "--force")
    rows = pd.read_csv(out / "campus_25fps.tracks.csv")
    summary = json.loads((out / "campus_25fps.summary.json").read_text())
    analysed = summary["analysis"]["frames"]
    assert summary["analysis"]["fps"] == 7 and not summary["analysis"]["every_frame"]
    # 21 frames span 0.8 s: the grid at 1/7 s takes 6 of them, about every 3.6th
    assert analysed == 6 and summary["counts"]["frames"] == 21
    clock = AnalysisClock(25.0, 7.0)
    expected = [k for k in range(21) if clock.take(k / 25)]
    assert len(expected) == analysed
    assert set(rows["frame"]) <= set(expected)
    assert np.all(np.diff(expected) >= 3) and np.all(np.diff(expected) <= 4)
    # the annotated MP4 keeps every input frame
    assert probe_video(out / "campus_25fps.annotated.mp4").frame_count == 21


def test_clock_is_regular_over_long_runs():
    clock = AnalysisClock(30.0, 7.0)
    taken = [k for k in range(3000) if clock.take(k / 30)]
    assert abs(len(taken) - 700) <= 1  # 100 s at 7 fps
    gaps = np.diff(taken)
    assert set(gaps) <= {4, 5}
