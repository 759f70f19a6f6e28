"""Issue 26, part A, point 9: a few corrupt packets do not lose the video. A real H.264 file is
written with PyAV and 4 of its 30 packets are overwritten; before the fix the run ended with
"decoding failed at frame 6" and every good frame after it was lost."""

from __future__ import annotations

import json
import logging

import av
import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.video import VideoReader

CORRUPT = (8, 12, 17, 23)


@pytest.fixture
def corrupt_clip(tmp_path):
    """30 frames of a moving bar, H.264 (a key frame every 5), 4 packets overwritten."""
    path = tmp_path / "bar.mp4"
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = 160, 120, "yuv420p"
        stream.options = {"g": "5"}
        noise = np.random.default_rng(0).integers(0, 40, (120, 160, 3), dtype=np.uint8)
        for i in range(30):
            image = noise.copy()
            image[:, i * 5 : i * 5 + 20] = 255
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    with av.open(str(path)) as src:
        packets = [(p.pos, p.size) for p in src.demux(src.streams.video[0]) if p.size]
    assert len(packets) == 30
    data = bytearray(path.read_bytes())
    for k in CORRUPT:
        pos, size = packets[k]
        data[pos + 4 : pos + size] = b"\xff" * (size - 4)  # keep the length prefix
    path.write_bytes(bytes(data))
    return path


def test_undecodable_frames_are_skipped_and_counted(corrupt_clip, caplog):
    reader = VideoReader(corrupt_clip)
    with caplog.at_level(logging.WARNING):
        frames = list(reader)
    assert reader.skipped_frames == len(CORRUPT)
    assert len(frames) >= 30 - 2 * len(CORRUPT)  # at most one more lost per corrupt packet
    assert frames[-1].index >= 27  # the end of the video is still there
    assert [f.index for f in frames] == sorted({f.index for f in frames})
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert warnings == [f"{corrupt_clip}: 4 undecodable frame(s) skipped (--strict-decode stops "
                        "at the first)"]  # fmt: skip


def test_strict_decode_stops_at_the_first(corrupt_clip):
    with pytest.raises(InputError, match=r"bar\.mp4: decoding failed at frame"):
        list(VideoReader(corrupt_clip, strict=True))


def test_process_keeps_the_good_frames(corrupt_clip, tmp_path):
    runner = CliRunner()
    out = tmp_path / "out"
    args = ["process", str(corrupt_clip), "-o", str(out), "--pose", "yolo", "--imgsz", "160",
            "--no-self-calibration", "--no-video", "--analysis-fps", "0"]  # fmt: skip
    result = runner.invoke(app, args, terminal_width=300)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "bar.summary.json").read_text())
    assert summary["input"]["frames_undecodable"] == 4
    assert summary["counts"]["frames"] >= 22

    strict = runner.invoke(app, [*args, "--strict-decode", "--force"], terminal_width=300)
    assert strict.exit_code == 2, strict.output
    lines = [line for line in strict.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "decoding failed at frame" in lines[0]
    assert "Traceback" not in strict.output
