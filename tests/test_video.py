"""Video decode/encode on the real example clip, and the bad inputs of ``mtvideo info``."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.video import VideoWriter, open_video, probe_video

runner = CliRunner()


def test_probe_example_clip(example_clip):
    meta = probe_video(example_clip)
    assert (meta.width, meta.height) == (768, 576)
    assert meta.frame_count == 150
    assert meta.codec == "h264"
    assert meta.fps_measured == pytest.approx(7.0, rel=1e-3)
    assert meta.duration_s == pytest.approx(150 / 7, abs=0.2)
    assert meta.rotation == 0


def test_decode_frames_and_timestamps(example_clip):
    with open_video(example_clip) as reader:
        frames = list(reader)
    assert len(frames) == 150
    assert [f.index for f in frames] == list(range(150))
    times = np.array([f.time_s for f in frames])
    assert times[0] == 0.0
    np.testing.assert_allclose(np.diff(times), 1 / 7, atol=1e-3)
    first = frames[0].image
    assert first.shape == (576, 768, 3) and first.dtype == np.uint8
    assert 20 < first.mean() < 235  # a real picture, not a blank frame


def test_fps_override_rescales_time(example_clip):
    with open_video(example_clip, fps=10.0) as reader:
        assert reader.fps == 10.0
        times = [f.time_s for f in reader]
    assert len(times) == 150
    assert times[-1] == pytest.approx(14.9)


def test_start_end_window(example_clip):
    with open_video(example_clip, start_s=2.0, end_s=4.0) as reader:
        frames = list(reader)
        expected = reader.expected_frames()
    assert frames[0].index == 14 and frames[-1].index == 27
    assert len(frames) == expected == 14


def test_start_beyond_end_is_an_error(example_clip):
    with pytest.raises(InputError, match="beyond the end"):
        open_video(example_clip, start_s=100.0)


@pytest.mark.parametrize("size", [(768, 576), (321, 239)])
def test_h264_round_trip(tmp_path, example_clip, size):
    out = tmp_path / "copy.mp4"
    w, h = size
    with open_video(example_clip, end_s=20 / 7) as reader:
        originals = [f.image[:h, :w] for f in reader]
    with VideoWriter(out, fps=7.0, size=(w, h), crf=18) as writer:
        for image in originals:
            writer.write(image)
    meta = probe_video(out)
    assert meta.codec == "h264" and meta.pixel_format == "yuv420p"
    assert meta.frame_count == len(originals) == 20
    assert meta.fps_measured == pytest.approx(7.0, rel=1e-3)
    assert (meta.width, meta.height) == (w + w % 2, h + h % 2)
    with open_video(out) as reader:
        decoded = [f.image[:h, :w] for f in reader]
    diffs = [
        np.abs(a.astype(int) - b.astype(int)).mean()
        for a, b in zip(originals, decoded, strict=True)
    ]
    assert max(diffs) < 3.0


def test_writer_failure_leaves_no_file(tmp_path):
    out = tmp_path / "broken.mp4"
    with pytest.raises(RuntimeError), VideoWriter(out, fps=7.0, size=(64, 48)) as writer:
        writer.write(np.zeros((48, 64, 3), np.uint8))
        raise RuntimeError("feeding stage failed")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture()
def bad_files(tmp_path, example_clip):
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video\n" * 20)
    truncated = tmp_path / "truncated.mp4"
    truncated.write_bytes(example_clip.read_bytes()[: example_clip.stat().st_size // 2])
    missing = tmp_path / "missing.mp4"
    return {"empty": empty, "text": text, "truncated": truncated, "missing": missing}


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("empty", "empty file"),
        ("text", "not a readable video"),
        ("truncated", "truncated"),
        ("missing", "no such file"),
    ],
)
def test_probe_bad_input(bad_files, kind, message):
    with pytest.raises(InputError, match=message) as info:
        probe_video(bad_files[kind])
    text = str(info.value)
    assert str(bad_files[kind]) in text and "\n" not in text


def test_info_cli_reports_good_and_bad(bad_files, example_clip):
    args = ["info", str(bad_files["empty"]), str(example_clip), str(bad_files["text"]),
            str(bad_files["truncated"]), str(bad_files["missing"])]  # fmt: skip
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 2
    assert "768×576" in result.stdout and "150" in result.stdout
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 4
    for kind in ("empty", "text", "truncated", "missing"):
        assert any(str(bad_files[kind]) in line for line in errors)


def test_info_json(example_clip):
    import json

    result = runner.invoke(app, ["info", "--json", str(example_clip)])
    assert result.exit_code == 0
    record = json.loads(result.stdout)
    assert record["frame_count"] == 150 and record["width"] == 768


def test_rotation_metadata_is_applied(tmp_path):
    import av

    path = tmp_path / "portrait.mp4"
    stored = np.zeros((32, 64, 3), np.uint8)
    stored[:, :16] = 255  # a white band on the left of the stored picture
    container = av.open(str(path), "w")
    stream = container.add_stream("libx264", rate=7)
    stream.width, stream.height, stream.pix_fmt = 64, 32, "yuv420p"
    stream.set_display_rotation(90)  # counter-clockwise, as phones record
    for _ in range(3):
        for packet in stream.encode(av.VideoFrame.from_ndarray(stored, format="rgb24")):
            container.mux(packet)
    for packet in stream.encode(None):
        container.mux(packet)
    container.close()

    meta = probe_video(path)
    assert meta.rotation == 90 and meta.display_size == (32, 64)
    with open_video(path) as reader:
        image = next(iter(reader)).image
    assert image.shape == (64, 32, 3)
    # turned 90° counter-clockwise, the left band becomes the bottom rows
    assert image[-12:].mean() > 200 and image[:40].mean() < 30
