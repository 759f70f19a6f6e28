"""Real footage has frames in which nobody is tracked: a clip with no people, people who leave and
come back, a rotated phone clip, a clip looped at a seam. Every one must finish, with the CSV and
the Parquet table holding the same rows (a header only when nobody is ever tracked).

The clips are made from the real example clip's frames and run through the real YOLO11n-pose
weights, as ``mtvideo process`` runs by default.
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.outputs.schema import KEYPOINT_COLUMNS

runner = CliRunner()


def _example_frames(example_clip: Path, n: int) -> list[np.ndarray]:
    with av.open(str(example_clip)) as container:
        frames = []
        for frame in container.decode(video=0):
            frames.append(frame.to_ndarray(format="rgb24"))
            if len(frames) == n:
                break
    return frames


def _write_clip(path: Path, frames: list[np.ndarray], fps: int = 7, rotation: int = 0) -> Path:
    h, w = frames[0].shape[:2]
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
        if rotation:
            stream.set_display_rotation(rotation)
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
    return path


@pytest.fixture(scope="module")
def clips(tmp_path_factory, example_clip) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("clips")
    real = _example_frames(example_clip, 20)
    black = [np.zeros_like(real[0]) for _ in range(8)]
    return {
        "nobody": _write_clip(folder / "nobody.mp4", black[:6]),
        "leave_return": _write_clip(folder / "leave_return.mp4", real[:10] + black + real[10:]),
        "rotated": _write_clip(folder / "rotated.mp4", real[:10], rotation=90),
        "looped": _write_clip(folder / "looped.mp4", real[:12] * 3),
    }


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nobody", "leave_return", "rotated", "looped"])
@pytest.mark.parametrize("keypoints", [False, True], ids=["default", "keypoints"])
def test_frames_without_people_finish(tmp_path, clips, name, keypoints):
    out = tmp_path / "out"
    args = ["process", str(clips[name]), "--pose", "yolo", "--no-video", "--output", str(out)]
    if keypoints:
        args.append("--keypoints")
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output

    csv = pd.read_csv(out / f"{name}.tracks.csv")
    parquet = pd.read_parquet(out / f"{name}.tracks.parquet")
    assert len(csv) == len(parquet)
    assert list(parquet.columns[-len(KEYPOINT_COLUMNS) :]) == [n for n, _ in KEYPOINT_COLUMNS]
    if keypoints:
        assert list(csv.columns) == list(parquet.columns)
    common = list(csv.columns)
    pd.testing.assert_frame_equal(
        csv[common].reset_index(drop=True),
        parquet[common].reset_index(drop=True),
        check_dtype=False,
        atol=0.051,  # the CSV rounds boxes to 0.1 px
    )
    summary = json.loads((out / f"{name}.summary.json").read_text())
    frames = summary["counts"]["frames"]
    assert summary["counts"]["rows"] == len(csv)
    if name == "nobody":
        assert len(csv) == 0 and frames == 6
    elif name == "leave_return":
        # people are tracked before and after the 8 black frames (10–17), which have no rows
        assert csv["frame"].min() < 10 and csv["frame"].max() > 17
        assert not csv["frame"].between(10, 17).any()
    elif name == "looped":
        assert frames == 36 and len(csv) > 0
