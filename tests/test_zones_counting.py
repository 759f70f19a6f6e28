"""Issue 28: counting on the ground that survives jitter, gaps and the ends of a line.

The synthetic tracks carry the example clip's own jitter: residuals of its per-frame positions
about their smoothed path, measured on the live YOLO runs with and without a camera file
(tests/fixtures/campus_walk_jitter.csv), applied in time order.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mtvideo.zones.ground import ground_zones
from mtvideo.zones.model import read_zones
from mtvideo.zones.tables import count_zones

FPS = 7.0
JITTER = np.loadtxt(
    Path(__file__).parent / "fixtures" / "campus_walk_jitter.csv", delimiter=",", comments="#",
    skiprows=4,
)  # fmt: skip


def _zones(tmp_path: Path, hysteresis_m: float = 0.5, **extra) -> object:
    data = {
        "hysteresis_m": hysteresis_m,
        "lines": [{"name": "door", "units": "m", "points": [[-5.0, 0.0], [5.0, 0.0]]}],
        "zones": [{"name": "hall", "units": "m", "points": [[-5, 2], [5, 2], [5, 8], [-5, 8]]}],
        **extra,
    }
    path = tmp_path / "zones.json"
    path.write_text(json.dumps(data))
    return ground_zones(read_zones(path), None, None)


def _rows(tracks: list[tuple[int, np.ndarray, np.ndarray]]) -> pd.DataFrame:
    """(track id, times, positions) → a per-frame table as ``process`` writes it."""
    parts = [
        pd.DataFrame({"frame": np.round(t * FPS).astype(int), "time_s": t, "track_id": tid,
                      "bev_x_m": xy[:, 0], "bev_y_m": xy[:, 1], "loc_sigma_m": 0.3})
        for tid, t, xy in tracks
    ]  # fmt: skip
    return pd.concat(parts, ignore_index=True)


def _walk(points: list[tuple[float, float]], seconds: list[float], start: int) -> tuple:
    """A walk through ``points`` taking ``seconds`` for each leg (0 m for standing), with the
    clip's jitter from row ``start`` of the residuals on."""
    t = np.arange(0, sum(seconds), 1 / FPS)
    knots = np.concatenate([[0], np.cumsum(seconds)])
    pts = np.asarray(points, float)
    xy = np.stack([np.interp(t, knots, pts[:, 0]), np.interp(t, knots, pts[:, 1])], axis=1)
    noise = JITTER[start : start + len(t)]
    return t, xy + noise


@pytest.mark.parametrize("start", range(0, 1400, 100))
def test_standing_on_a_line_for_10s_crosses_it_once(tmp_path, start):
    """Walk up to the line, stand on it for 10 s with the clip's jitter, walk on: one
    crossing; stand and go back: none."""
    zones = _zones(tmp_path)
    across = _walk([(0, -3), (0, 0), (0, 0), (0, 3)], [2.5, 10, 2.5], start)
    back = _walk([(1, -3), (1, 0), (1, 0), (1, -3)], [2.5, 10, 2.5], start + 120)
    counts = count_zones(zones, _rows([(1, *across), (2, *back)]), 10.0)
    crossed = counts.crossings[counts.crossings["split"] == 0]
    assert crossed["track_id"].tolist() == [1]
    assert crossed["direction"].tolist() == ["positive"]  # left of (-5,0)→(5,0) is +y


def test_without_the_band_the_jitter_counts_many_times(tmp_path):
    """The same walks with no hysteresis: the jitter crosses the line over and over, which is
    what the band prevents (the test above then fails)."""
    zones = _zones(tmp_path, hysteresis_m=0.0)
    counts = []
    for start in range(0, 1400, 100):
        across = _walk([(0, -3), (0, 0), (0, 0), (0, 3)], [2.5, 10, 2.5], start)
        counts.append(len(count_zones(zones, _rows([(1, *across)]), 10.0).crossings))
    assert max(counts) > 1


def test_only_between_the_ends_of_a_line(tmp_path):
    """Walking past the end of a line is no crossing; walking through it is."""
    zones = _zones(tmp_path)
    beyond = _walk([(7, -3), (7, 3)], [5.0], 0)
    through = _walk([(4, -3), (4, 3)], [5.0], 200)
    counts = count_zones(zones, _rows([(1, *beyond), (2, *through)]), 10.0)
    assert counts.crossings["track_id"].tolist() == [2]


def test_a_person_lost_and_found_counts_once_or_is_a_split(tmp_path):
    """Lost for 2 s (bridged, here under a new track id) while crossing the line and entering
    the hall: one crossing, one entry, one person. Lost for 6 s: a split row, no crossing, and
    the visit cut by the loss is counted in splits."""
    zones = _zones(tmp_path)
    t, xy = _walk([(0, -3), (0, 6), (0, 6)], [9.0, 6.0], 300)
    gap = (t > 2.0) & (t < 4.0)
    bridged = count_zones(zones, _rows([(1, t[t <= 2], xy[t <= 2]), (2, t[t >= 4], xy[t >= 4])]),
                          10.0)  # fmt: skip
    assert bridged.crossings[["track_id", "direction", "split"]].values.tolist() == [
        [2, "positive", 0]
    ]
    assert bridged.crossings["gap_s"].iloc[0] > 1.9
    hall = bridged.zones.iloc[0]
    assert (hall["entries"], hall["people"], hall["visits"], hall["splits"]) == (1, 1, 1, 0)
    assert gap.any()

    t2, xy2 = _walk([(0, -3), (0, 4), (0, 4), (0, 4)], [7.0, 3.0, 9.0], 500)
    lost = (t2 > 1.5) & (t2 < 7.5) | (t2 > 11) & (t2 < 17.5)
    split = count_zones(zones, _rows([(7, t2[~lost], xy2[~lost])]), 10.0)
    assert split.crossings[["direction", "split"]].values.tolist() == [["positive", 1]]
    hall = split.zones.iloc[0]
    assert (hall["entries"], hall["visits"], hall["splits"]) == (0, 2, 1)


def test_occupancy_and_peak(tmp_path):
    """Two people in the hall at once from 4 s to 6 s: peak 2 then, and the bins hold them."""
    zones = _zones(tmp_path)
    a = _walk([(-3, 0), (-3, 5), (-3, 5), (-3, 0)], [2.0, 6.0, 2.0], 700)
    b = _walk([(3, 0), (3, 5), (3, 5), (3, 0)], [2.0, 2.0, 2.0], 900)
    b = (b[0] + 3.0, b[1])
    counts = count_zones(zones, _rows([(1, *a), (2, *b)]), 5.0)
    hall = counts.zones.iloc[0]
    assert hall["peak_occupancy"] == 2 and 3.5 < hall["peak_time_s"] < 5.0
    occ = counts.occupancy
    assert occ["people"].tolist()[:2] == [2, 2]
    dwell_sum = sum(v.dwell_s for v in counts.visits)
    assert occ["mean_occupancy"].sum() * 5.0 == pytest.approx(dwell_sum)
