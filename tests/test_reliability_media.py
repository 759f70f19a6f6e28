"""Issue 13, item 6: odd frame sizes, variable frame rates, files cut short and file names in
scripts the plot font lacks. The clips are tiny synthetic ones written with PyAV here."""

from __future__ import annotations

import warnings
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.video import VideoWriter, open_video, probe_video

runner = CliRunner()

#: 10 fps, then 2.5 fps, then 20 fps: 30 frames over 5.5 s (a constant 10 fps would last 3 s)
VFR_TIMES = [i * 0.1 for i in range(10)] + [1.0 + i * 0.4 for i in range(10)]
VFR_TIMES += [5.0 + i * 0.05 for i in range(10)]


def _write_vfr(path: Path, times: list[float], size=(64, 48)) -> Path:
    """An H.264 MP4 whose frames sit at ``times`` (millisecond clock), a grey ramp over time."""
    container = av.open(str(path), "w")
    stream = container.add_stream("libx264", rate=10)
    stream.width, stream.height, stream.pix_fmt = *size, "yuv420p"
    stream.codec_context.time_base = Fraction(1, 1000)
    for i, t in enumerate(times):
        image = np.full((size[1], size[0], 3), (i * 8) % 256, np.uint8)
        frame = av.VideoFrame.from_ndarray(image, format="rgb24")
        frame.pts, frame.time_base = round(t * 1000), Fraction(1, 1000)
        for packet in stream.encode(frame):
            container.mux(packet)
    for packet in stream.encode(None):
        container.mux(packet)
    container.close()
    return path


def _frame_times(path: Path) -> list[float]:
    with open_video(path) as reader:
        return [f.time_s for f in reader]


def test_writer_keeps_variable_frame_times(tmp_path):
    src = _write_vfr(tmp_path / "vfr.mp4", VFR_TIMES)
    with open_video(src) as reader:
        frames = list(reader)
    assert [f.time_s for f in frames] == pytest.approx(VFR_TIMES, abs=1e-3)
    out = tmp_path / "copy.mp4"
    with VideoWriter(out, fps=reader.fps, size=reader.size) as writer:
        for f in frames:
            writer.write(f.image, f.time_s)
    assert _frame_times(out) == pytest.approx(VFR_TIMES, abs=1e-3)
    assert probe_video(out).frame_count == len(VFR_TIMES)


def test_writer_starts_at_zero_and_keeps_constant_rate_without_times(tmp_path):
    out = tmp_path / "cfr.mp4"
    with VideoWriter(out, fps=30000 / 1001, size=(32, 32)) as writer:
        for i in range(12):
            writer.write(np.full((32, 32, 3), i * 20, np.uint8))
    expected = [i * 1001 / 30000 for i in range(12)]
    assert _frame_times(out) == pytest.approx(expected, abs=1e-6)
    late = tmp_path / "late.mp4"  # frames of a --start 10 window: the MP4 still starts at 0
    with VideoWriter(late, fps=10, size=(32, 32)) as writer:
        for t in (10.0, 10.1, 10.5):
            writer.write(np.zeros((32, 32, 3), np.uint8), t)
    assert _frame_times(late) == pytest.approx([0.0, 0.1, 0.5], abs=1e-3)


def test_process_keeps_variable_frame_times(tmp_path):
    src = _write_vfr(tmp_path / "vfr.mp4", VFR_TIMES, size=(96, 64))
    out = tmp_path / "out"
    args = ["process", str(src), "-o", str(out), "--pose", "yolo", "--imgsz", "160"]
    result = runner.invoke(app, [*args, "--format", "csv"], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert _frame_times(out / "vfr.annotated.mp4") == pytest.approx(VFR_TIMES, abs=2e-3)


def test_odd_size_is_padded_by_replicating_the_edge(tmp_path):
    """641×479 → 642×480, as docs/outputs.md's file table says: the extra column and row repeat
    the last ones, nothing of the picture is cut and pixel coordinates stay those of the input."""
    rng = np.random.default_rng(7)
    cells = rng.integers(40, 256, (60, 81, 1), dtype=np.uint8).repeat(3, axis=2)  # grey: no
    image = cells.repeat(8, axis=0).repeat(8, axis=1)[:479, :641]  # chroma loss; 8 px cells
    out = tmp_path / "odd.mp4"
    with VideoWriter(out, fps=7, size=(641, 479), crf=10) as writer:
        for _ in range(3):
            writer.write(np.ascontiguousarray(image))
    meta = probe_video(out)
    assert (meta.width, meta.height) == (642, 480)
    with open_video(out) as reader:
        decoded = next(iter(reader)).image.astype(int)
    assert np.abs(decoded[:479, :641] - image).mean() < 3.0
    assert np.abs(decoded[:479, 641] - decoded[:479, 640]).mean() < 3.0
    assert np.abs(decoded[479, :641] - decoded[478, :641]).mean() < 3.0
    assert decoded[:479, 641].mean() > 40  # the edge, not a black border


def _faststart_clip(tmp_path: Path) -> Path:
    path = tmp_path / "fast.mp4"
    rng = np.random.default_rng(0)
    with VideoWriter(path, fps=7.0, size=(96, 64)) as writer:  # +faststart: the index first
        for _ in range(40):
            writer.write(rng.integers(0, 256, (64, 96, 3), dtype=np.uint8))
    data = path.read_bytes()
    assert 0 < data.find(b"moov") < data.find(b"mdat")
    return path


@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.9])
def test_faststart_file_cut_short_is_reported_truncated(tmp_path, fraction):
    data = _faststart_clip(tmp_path).read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(InputError, match="truncated video: the file ends inside frame") as info:
        probe_video(cut)
    assert "of 40" in str(info.value) and "corrupt packet" not in str(info.value)
    result = runner.invoke(app, ["info", str(cut)], terminal_width=200)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and "truncated" in lines[0]


# -- the BEV plot's title ------------------------------------------------------------------


def _plot(tmp_path: Path, title: str) -> list[str]:
    from mtvideo.outputs.plot import plot_bev

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plot_bev(tmp_path / "bev.png", {1: np.array([[0.0, 5.0], [1.0, 6.0]])},
                 Camera.default((640, 480)), (640, 480), title=title)  # fmt: skip
    assert (tmp_path / "bev.png").stat().st_size > 0
    return [str(w.message) for w in caught]


def test_cjk_file_name_plots_without_glyph_warnings(tmp_path):
    assert _plot(tmp_path, "東京駅 café.mp4: 1 tracks") == []


def test_title_keeps_every_character_visible():
    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font

    from mtvideo.outputs.plot import title_font

    name = "東京駅 café ⤀.mp4"  # ⤀ (U+2900) is in DejaVu Serif, not in DejaVu Sans
    shown, families = title_font(name)
    files = [font_manager.findfont(font_manager.FontProperties(family=f)) for f in families]
    covered = set().union(*(FT2Font(f).get_charmap() for f in files))
    assert all(ord(c) in covered or c.isspace() for c in shown), (shown, families)
    assert "café" in shown and "⤀" in shown and len(families) > 1  # a fallback font drew it
    for char in "東京駅":  # shown as the glyph where a font has it, else as its escape
        assert char in shown or f"\\u{ord(char):04x}" in shown
    assert title_font("campus_walk.mp4: 3 tracks")[0] == "campus_walk.mp4: 3 tracks"
