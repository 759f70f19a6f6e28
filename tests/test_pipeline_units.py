"""Pipeline units: 2 Hz resampling of track histories, table sinks, drawing."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mtvideo.camera import Camera
from mtvideo.outputs import schema
from mtvideo.outputs.render import FrameAnnotator, TrackDrawing
from mtvideo.outputs.tables import CsvSink, ParquetSink
from mtvideo.pipeline.history import TrackHistory


def _kps(value: float) -> np.ndarray:
    k = np.zeros((17, 3), np.float32)
    k[:, 0] = value
    k[:, 1] = 2 * value
    k[:, 2] = 0.9
    return k


def test_window_takes_steps_half_a_second_apart():
    fps = 7.0
    hist = TrackHistory(fps)
    for i in range(30):
        hist.add(1, i / fps, _kps(i))
    now = 29 / fps
    win, n = hist.window(1, now)
    assert n == 4
    # steps at now-1.5, now-1.0, now-0.5, now, oldest first; each within half a frame of a frame
    np.testing.assert_allclose(win[:, 0, 0], [19, 22, 26, 29], atol=1e-4)
    assert np.all(win[:, :, 2] > 0)


def test_window_interpolates_between_sparse_observations():
    hist = TrackHistory(10.0)
    for t in np.arange(0.0, 2.01, 0.4):  # the detector only found the person every 4th frame
        hist.add(1, float(t), _kps(float(t)))
    win, n = hist.window(1, 2.0)
    assert n == 4
    np.testing.assert_allclose(win[:, 0, 0], [0.5, 1.0, 1.5, 2.0], atol=1e-5)


def test_window_stops_at_a_gap_and_at_the_track_start():
    hist = TrackHistory(10.0, max_gap_s=0.75)
    for t in (0.0, 0.1, 0.2, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0):  # a 1.3 s gap
        hist.add(7, t, _kps(t))
    win, n = hist.window(7, 2.0)
    assert n == 2  # 2.0 and 1.5; 1.0 falls in the gap
    np.testing.assert_allclose(win[:2, 0, 0], [1.5, 2.0], atol=1e-6)
    assert np.all(win[2:] == 0)
    short, n_short = hist.window(7, 0.2)
    assert n_short == 1 and short[0, 0, 0] == pytest.approx(0.2)
    assert hist.window(99, 2.0)[1] == 0


def test_history_memory_is_bounded():
    hist = TrackHistory(30.0)
    for i in range(3000):
        hist.add(1, i / 30, _kps(i))
    assert len(hist._tracks[1].times) < 30 * (hist.horizon_s + 0.1)
    hist.forget_stale(1000.0)
    assert len(hist) == 0


def test_missing_keypoints_stay_missing_when_interpolated():
    hist = TrackHistory(4.0)
    a, b = _kps(0), _kps(1)
    b[3, 2] = 0.0
    hist.add(1, 0.0, a)
    hist.add(1, 0.25, _kps(0.5))
    hist.add(1, 0.75, b)
    win, n = hist.window(1, 0.75)
    assert n == 2
    assert win[0, 3, 2] > 0 and win[1, 3, 2] == 0  # the current step is observed as is


def _rows(n: int) -> dict:
    cols = {}
    for name, dtype in schema.columns(True):
        cols[name] = np.arange(n, dtype=dtype) if dtype.startswith("int") else np.full(n, 1.5)
    cols["pred1_x_m"] = np.full(n, np.nan)
    return cols


def test_table_sinks_write_the_schema(tmp_path):
    csv = CsvSink(tmp_path / "t.csv", schema.columns(False))
    pq = ParquetSink(tmp_path / "t.parquet", schema.columns(True), row_group_rows=3)
    for _ in range(3):
        csv.write(_rows(2))
        pq.write(_rows(2))
    assert not (tmp_path / "t.csv").exists()  # nothing under the final name before close
    csv.close()
    pq.close()
    a = pd.read_csv(tmp_path / "t.csv")
    b = pd.read_parquet(tmp_path / "t.parquet")
    assert list(a.columns) == [n for n, _ in schema.columns(False)]
    assert list(b.columns) == [n for n, _ in schema.columns(True)]
    assert len(a) == len(b) == 6
    assert a["pred1_x_m"].isna().all() and b["pred1_x_m"].isna().all()
    assert (tmp_path / "t.csv").read_text().splitlines()[1].split(",")[16] == ""


def test_aborted_sinks_leave_nothing(tmp_path):
    csv = CsvSink(tmp_path / "t.csv", schema.columns(False))
    pq = ParquetSink(tmp_path / "t.parquet", schema.columns(True))
    csv.write(_rows(2))
    pq.write(_rows(2))
    csv.abort()
    pq.abort()
    assert list(tmp_path.iterdir()) == []


def test_annotator_draws_tracks_and_inset(example_camera):
    cam = Camera.from_file(example_camera)
    ann = FrameAnnotator(cam, (768, 576), fps=7.0)
    image = np.zeros((576, 768, 3), np.uint8)
    kps = np.zeros((17, 3))
    kps[:, 0] = np.linspace(300, 330, 17)
    kps[:, 1] = np.linspace(200, 300, 17)
    kps[:, 2] = 0.9
    ground, _ = cam.ground_point(np.array([[315.0, 300.0]]))
    pred = ground + np.linspace(0.5, 3, 6)[:, None] * np.array([[1.0, 0.0]])
    drawing = TrackDrawing(3, np.array([290, 190, 340, 305.0]), kps, 20.0, ground[0], pred)
    out = ann.draw(image, [drawing])
    assert out.shape == image.shape and image.max() == 0  # input untouched
    assert out[200:300, 290:340].max() > 0  # skeleton drawn
    panel = out[8 : 8 + ann.panel, 768 - ann.panel - 8 : 768 - 8]
    assert panel.mean() > 10  # the BEV inset is there
