"""The per-person table: hand-computed values on small synthetic tracks, and the real example clip.

Every synthetic track is sampled at 7 fps (the example clip's rate), so a 0.5 s bin holds 3 or 4
rows: with ``t = k / 7``, row ``k`` falls in bin ``floor(2k / 7)`` of a track that starts at 0 and
spans a whole number of 0.5 s. Bin 0 holds k = 0..3 (mean time 1.5 / 7 = 0.2143 s), bin 1 holds
k = 4..6 (5 / 7 = 0.7143 s), and so on; the last bin also takes the row on its right edge.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.errors import InputError
from mtvideo.outputs.people import (
    PEOPLE_COLUMNS,
    combine_people,
    people_table,
    write_people_csv,
    write_people_parquet,
)
from mtvideo.outputs.schema import BASE_COLUMNS

FPS = 7.0
NAMES = [name for name, _ in PEOPLE_COLUMNS]


def track(tid: int, frames, x, y, distance=None, closest=None, closest_s=None) -> pd.DataFrame:
    """Per-frame rows of one track with every column ``mtvideo process`` writes."""
    frames = np.asarray(frames, dtype=np.int64)
    n = len(frames)
    cols = {name: np.full(n, np.nan) for name, _ in BASE_COLUMNS}
    nan = np.full(n, np.nan)
    cols.update(
        frame=frames,
        time_s=frames / FPS,
        track_id=np.full(n, tid),
        bev_x_m=np.broadcast_to(np.asarray(x, float), n).copy(),
        bev_y_m=np.broadcast_to(np.asarray(y, float), n).copy(),
        distance_m=nan if distance is None else np.asarray(distance, float),
        closest_pred_m=nan if closest is None else np.asarray(closest, float),
        closest_pred_s=nan if closest_s is None else np.asarray(closest_s, float),
        n_obs=np.ones(n, np.int64),
        predicted=np.isfinite(nan if closest is None else np.asarray(closest, float)).astype(int),
    )
    return pd.DataFrame(cols)[[name for name, _ in BASE_COLUMNS]]


def one(table: pd.DataFrame, tid: int) -> SimpleNamespace:
    """Track ``tid``'s row, each value as its own column's type (a Series would mix them)."""
    (record,) = [r for r in table.to_dict("records") if r["track_id"] == tid]
    return SimpleNamespace(**record)


def frame_to_frame_path(rows: pd.DataFrame) -> float:
    return float(np.hypot(np.diff(rows["bev_x_m"]), np.diff(rows["bev_y_m"])).sum())


# a straight walk at 1.2 m/s along +x for 10 s: frames 0..70, 71 rows, 20 bins of 0.5 s.
# The first node is the mean of k = 0..3, t = 1.5/7 = 0.2143 s, x = 1.2 * 0.2143 = 0.2571 m; the
# last is the mean of k = 67..70, t = 68.5/7 = 9.7857 s, x = 11.7429 m. Bin means of a straight
# line lie on it and the median of 3 keeps them, so path = 1.2 * (9.7857 - 0.2143) = 11.486 m
# (not 12: half a bin is lost at each end) and the mean speed is exactly 1.2 m/s.
WALK_FRAMES = np.arange(71)
WALK_PATH = 1.2 * (68.5 - 1.5) / FPS


def test_straight_walk_exact():
    t = WALK_FRAMES / FPS
    people = people_table(track(3, WALK_FRAMES, 1.2 * t, 2.0))
    p = one(people, 3)
    assert (p.first_frame, p.last_frame, p.rows) == (0, 70, 71)
    assert (p.first_s, p.last_s, p.duration_s) == pytest.approx((0.0, 10.0, 10.0))
    assert p.path_length_m == pytest.approx(WALK_PATH, abs=1e-9)
    assert p.mean_speed_mps == pytest.approx(1.2, abs=1e-9)
    assert p.p95_speed_mps == pytest.approx(1.2, abs=1e-9)
    assert (p.entry_x_m, p.entry_y_m) == pytest.approx((1.2 * 1.5 / FPS, 2.0))
    assert (p.exit_x_m, p.exit_y_m) == pytest.approx((1.2 * 68.5 / FPS, 2.0))


def test_straight_walk_with_jitter_is_not_inflated():
    rng = np.random.default_rng(17)
    t = WALK_FRAMES / FPS
    noise = rng.normal(0.0, 0.08, size=(2, len(t)))  # 8 cm, like MT's frame-to-frame jitter
    rows = track(3, WALK_FRAMES, 1.2 * t + noise[0], 2.0 + noise[1])
    p = one(people_table(rows), 3)
    assert p.path_length_m == pytest.approx(WALK_PATH, abs=0.3)
    assert p.mean_speed_mps == pytest.approx(1.2, abs=0.03)
    assert p.p95_speed_mps == pytest.approx(1.2, abs=0.35)
    assert p.entry_x_m == pytest.approx(0.2571, abs=0.1)
    assert p.exit_x_m == pytest.approx(11.7429, abs=0.1)
    # summed frame to frame, the same jitter adds about a third to the path
    assert frame_to_frame_path(rows) > WALK_PATH + 1.5


def test_rows_the_localizer_doubts_barely_count():
    # The straight walk, but in bins 9 and 10 (k = 32..34 and 35..38) two rows each are placed
    # 3 m off with loc_sigma_m = 5 m, the others have 0.2 m: weighted 1/25 against 1/0.04, the
    # four count 0.16 % of a good row each, and the path stays 11.486 m within 2 cm. With equal
    # weights the two bins move by (2, 2) and (1.5, 1.5) m, neighbours the median of 3 cannot
    # both remove: the path grows by about 2 m.
    t = WALK_FRAMES / FPS
    x, y = 1.2 * t, np.full(len(t), 2.0)
    bad = [32, 33, 35, 36]
    x[bad] += 3.0
    y[bad] += 3.0
    rows = track(3, WALK_FRAMES, x, y)
    rows["loc_sigma_m"] = np.where(np.isin(WALK_FRAMES, bad), 5.0, 0.2)
    p = one(people_table(rows), 3)
    assert p.path_length_m == pytest.approx(WALK_PATH, abs=0.02)
    assert p.p95_speed_mps == pytest.approx(1.2, abs=0.05)
    unweighted = one(people_table(rows.drop(columns=["loc_sigma_m"])), 3)
    assert unweighted.path_length_m > WALK_PATH + 1.5


def test_an_outlying_end_node_is_pulled_back():
    # The last bin (k = 67..70) of the straight walk sits 1.5 m to the side. Tukey's end-point
    # rule takes the median of that node (y = 3.5), its neighbour (y = 2) and the line through
    # the two before it, extrapolated to its time (y = 2): the exit is (11.743, 2) exactly and
    # the path exactly the straight walk's.
    t = WALK_FRAMES / FPS
    y = np.where(WALK_FRAMES >= 67, 3.5, 2.0)
    p = one(people_table(track(3, WALK_FRAMES, 1.2 * t, y)), 3)
    assert (p.exit_x_m, p.exit_y_m) == pytest.approx((1.2 * 68.5 / FPS, 2.0))
    assert p.path_length_m == pytest.approx(WALK_PATH, abs=1e-9)


def test_standing_person_barely_moves_despite_jitter():
    # Standing at (5, 5) with 8 cm jitter per axis. Frame to frame, each step is the difference of
    # two jitters (8 * sqrt(2) cm per axis), whose length averages 0.08 * sqrt(pi) = 0.142 m: over
    # 70 steps about 9.9 m, as if the person walked at 1 m/s. A bin mean of ~3.5 rows has
    # 8 / sqrt(3.5) = 4.3 cm per axis, the median of 3 about 0.67 of that (2.9 cm); 20 node steps
    # of about 2.9 * sqrt(2) cm per axis average 0.029 * sqrt(pi) = 5.1 cm each: about 1.0 m at
    # most (neighbouring medians share rows, so their steps are smaller: 0.4-0.8 m over seeds).
    rng = np.random.default_rng(5)
    noise = rng.normal(0.0, 0.08, size=(2, 71))
    rows = track(1, WALK_FRAMES, 5.0 + noise[0], 5.0 + noise[1])
    p = one(people_table(rows), 1)
    naive = frame_to_frame_path(rows)
    assert naive == pytest.approx(9.9, rel=0.2)
    assert p.path_length_m < 1.2
    assert p.path_length_m < 0.15 * naive
    assert p.mean_speed_mps < 0.12
    assert math.hypot(p.entry_x_m - 5, p.entry_y_m - 5) < 0.15


def test_gap_longer_than_a_second_is_not_walked():
    # 1 m/s for 3 s (frames 0..21), lost for 3 s, found again 20 m further on (a jump that would
    # read as 6.7 m/s), then 1 m/s for 3 s (frames 42..63). Each 3 s segment has 6 bins; its
    # first node is t0 + 1.5/7 and its last t0 + 19.5/7 (k = 18..21), so each adds
    # 18/7 = 2.5714 m over 2.5714 s; together 5.1429 m at 1 m/s.
    first = np.arange(22)
    second = np.arange(42, 64)
    rows = pd.concat(
        [
            track(7, first, first / FPS, 0.0),
            track(7, second, 20.0 + second / FPS, 0.0),
        ]
    )
    p = one(people_table(rows), 7)
    assert p.rows == 44 and (p.first_frame, p.last_frame) == (0, 63)
    assert p.duration_s == pytest.approx(9.0)
    assert p.path_length_m == pytest.approx(2 * 18 / FPS, abs=1e-9)
    assert p.mean_speed_mps == pytest.approx(1.0, abs=1e-9)
    assert p.p95_speed_mps == pytest.approx(1.0, abs=1e-9)
    assert p.entry_x_m == pytest.approx(1.5 / FPS)
    assert p.exit_x_m == pytest.approx(20.0 + (42 + 19.5) / FPS)
    # a hole of 0.57 s (frames 25..28 missing) is bridged: the walk goes on through it
    short = np.setdiff1d(np.arange(71), np.arange(25, 29))
    q = one(people_table(track(8, short, 1.2 * short / FPS, 0.0)), 8)
    assert q.path_length_m == pytest.approx(WALK_PATH, abs=1e-9)


def test_one_row_track_and_empty_positions():
    rows = pd.concat(
        [
            track(4, [12], 3.0, -1.0, distance=[14.5], closest=[9.0], closest_s=[2.5]),
            track(5, [0, 1, 2], np.nan, np.nan),
            track(6, np.arange(8), [0.0, np.nan, 0.2, 0.3, np.nan, 0.5, 0.6, 0.7], 0.0),
        ]
    )
    people = people_table(rows)
    assert list(people["track_id"]) == [4, 5, 6]
    p = one(people, 4)
    assert (p.rows, p.first_frame, p.last_frame, p.duration_s) == (1, 12, 12, 0.0)
    assert p.path_length_m == 0.0
    assert math.isnan(p.mean_speed_mps) and math.isnan(p.p95_speed_mps)
    assert (p.entry_x_m, p.entry_y_m, p.exit_x_m, p.exit_y_m) == (3.0, -1.0, 3.0, -1.0)
    assert (p.min_distance_m, p.min_distance_s, p.min_distance_frame) == (14.5, 12 / FPS, 12)
    assert p.min_closest_pred_m == 9.0
    assert p.min_closest_pred_s == pytest.approx(12 / FPS + 2.5)
    # no position at all: counted, but nothing to measure
    q = one(people, 5)
    assert q.rows == 3 and math.isnan(q.path_length_m) and math.isnan(q.entry_x_m)
    assert pd.isna(q.min_distance_frame) and pd.isna(q.min_closest_pred_frame)
    # empty cells are skipped: 6 positions over 1 s, 2 bins, k = 0, 2, 3 and k = 5, 6, 7;
    # nodes x = 0.5/3 m at 5/21 s and x = 0.6 m at 18/21 s: 0.4333 m in 13/21 s, 0.7 m/s
    r = one(people, 6)
    assert r.rows == 8
    assert r.path_length_m == pytest.approx(0.6 - 0.5 / 3)
    assert r.mean_speed_mps == pytest.approx(0.7)


def test_min_distance_and_predicted_closest_approach():
    # The distance falls by 1 m/s to 10 m at t = 5 s (frame 35), then rises again:
    # d = 10 + |k - 35| / 7. Bins 8..11 hold k = 28..31, 32..34, 35..38, 39..41, with mean
    # distances 10 + 5.5/7, 10 + 2/7, 10 + 1.5/7, 10 + 5/7 (= 10.786, 10.286, 10.214, 10.714).
    # The median of 3 lifts the sharp bottom: node 9 becomes med(10.786, 10.286, 10.214) = 10.286
    # and node 10 med(10.286, 10.214, 10.714) = 10.286. The minimum is 10 + 2/7 m, first reached
    # at node 9, at the mean time of k = 32..34, 33/7 s, nearest row frame 33.
    k = WALK_FRAMES
    distance = 10 + np.abs(k - 35) / FPS
    # the predicted closest approach: 8 m, 1.5 s ahead, predicted at frame 20 (t = 2.857 s)
    closest = np.where(k < 10, np.nan, 12.0)
    closest[20] = 8.0
    closest_s = np.where(np.isnan(closest), np.nan, 3.0)
    closest_s[20] = 1.5
    rows = track(2, k, 0.0, 0.0, distance=distance, closest=closest, closest_s=closest_s)
    p = one(people_table(rows), 2)
    assert p.min_distance_m == pytest.approx(10 + 2 / FPS)
    assert p.min_distance_s == pytest.approx(33 / FPS)
    assert p.min_distance_frame == 33
    assert p.min_closest_pred_m == 8.0
    assert p.min_closest_pred_s == pytest.approx(20 / FPS + 1.5)
    assert p.min_closest_pred_frame == 20


def test_columns_dtypes_order_and_input_untouched():
    rows = pd.concat([track(9, [3, 4], [0, 1], 0), track(2, [0, 1, 2], 0, 0)])
    before = rows.copy()
    people = people_table(rows)
    assert list(people.columns) == NAMES
    assert [str(d) for d in people.dtypes] == [d for _, d in PEOPLE_COLUMNS]
    assert list(people["track_id"]) == [2, 9]
    pd.testing.assert_frame_equal(rows, before)
    empty = people_table(rows.iloc[:0])
    assert list(empty.columns) == NAMES and empty.empty
    with pytest.raises(InputError, match="bev_x_m"):
        people_table(rows.drop(columns=["bev_x_m"]))


def test_combine_and_write(tmp_path):
    a = people_table(track(1, WALK_FRAMES, 1.2 * WALK_FRAMES / FPS, 0.0))
    b = people_table(pd.concat([track(1, [0], 1, 1), track(4, [5, 6], 2, 2)]))
    both = combine_people({"clips/a.mp4": a, "b.mp4": b})
    assert list(both.columns) == ["video", *NAMES]
    assert list(both["video"]) == ["clips/a.mp4", "b.mp4", "b.mp4"]
    assert list(both["track_id"]) == [1, 1, 4]
    assert str(both["rows"].dtype) == "int64"
    assert list(combine_people({}).columns) == ["video", *NAMES]

    write_people_csv(both, tmp_path / "all_people.csv")
    back = pd.read_csv(tmp_path / "all_people.csv")
    assert list(back.columns) == ["video", *NAMES]
    assert back["path_length_m"].iloc[0] == pytest.approx(WALK_PATH, abs=1e-3)
    text = (tmp_path / "all_people.csv").read_text()
    assert ",," in text  # NaN speeds of the one-row track are empty cells
    assert "nan" not in text.lower() and "<NA>" not in text
    write_people_parquet(a, tmp_path / "a.people.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a.people.parquet"), a)
    # written atomically: no temporary file left beside them
    assert {p.name for p in tmp_path.iterdir()} == {"all_people.csv", "a.people.parquet"}


# --- the real example clip -------------------------------------------------------------------


@pytest.fixture(scope="module")
def clip_rows(tmp_path_factory, example_clip, example_camera) -> pd.DataFrame:
    """``mtvideo process`` on the clip's first 6 s (42 frames) with the real YOLO weights."""
    from mtvideo.cli import app

    out = tmp_path_factory.mktemp("people")
    result = CliRunner().invoke(
        app,
        [
            "process",
            str(example_clip),
            "--camera",
            str(example_camera),
            "--pose",
            "yolo",
            "--end",
            "6",
            "--no-video",
            "--format",
            "csv",
            "--output",
            str(out),
        ],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "campus_walk.tracks.csv")


def weighted_mean(rows: pd.DataFrame) -> tuple[float, float]:
    w = 1 / rows["loc_sigma_m"].to_numpy() ** 2
    return tuple(float(np.average(rows[c], weights=w)) for c in ("bev_x_m", "bev_y_m"))


def test_agrees_with_the_per_frame_table(clip_rows):
    people = people_table(clip_rows)
    groups = clip_rows.groupby("track_id")
    assert list(people["track_id"]) == sorted(groups.groups)
    assert len(people) >= 4
    by_id = people.set_index("track_id")
    pd.testing.assert_series_equal(by_id["rows"], groups.size(), check_names=False)
    pd.testing.assert_series_equal(by_id["first_frame"], groups["frame"].min(), check_names=False)
    pd.testing.assert_series_equal(by_id["last_frame"], groups["frame"].max(), check_names=False)
    np.testing.assert_allclose(by_id["first_s"], groups["time_s"].min())
    np.testing.assert_allclose(by_id["duration_s"], groups["time_s"].max() - groups["time_s"].min())
    np.testing.assert_allclose(by_id["min_closest_pred_m"], groups["closest_pred_m"].min())
    for tid, rows in groups:
        p = one(people, tid)
        if p.duration_s < 1.0:
            continue
        # entry and exit: within MT's jitter of the first and last half second's mean, weighted
        # by 1 / loc_sigma_m² (a person entering half out of the frame is placed metres off,
        # with a sigma of metres: on this clip one such row would move the plain mean by 3 m)
        head = rows[rows["time_s"] < rows["time_s"].min() + 0.5]
        tail = rows[rows["time_s"] > rows["time_s"].max() - 0.5]
        assert math.dist((p.entry_x_m, p.entry_y_m), weighted_mean(head)) < 0.5
        assert math.dist((p.exit_x_m, p.exit_y_m), weighted_mean(tail)) < 0.5
        # the smoothed path is at least the straight line from entry to exit, and shorter than
        # the jittery frame-to-frame sum
        net = math.dist((p.entry_x_m, p.entry_y_m), (p.exit_x_m, p.exit_y_m))
        assert net - 1e-9 <= p.path_length_m < frame_to_frame_path(rows)
        assert rows["distance_m"].min() - 0.5 <= p.min_distance_m <= rows["distance_m"].max()
        assert p.first_s <= p.min_distance_s <= p.last_s
    # people on the plaza walk at 0.3 to 2 m/s
    walkers = by_id[by_id["duration_s"] >= 3]
    assert len(walkers) >= 3
    assert walkers["mean_speed_mps"].between(0.2, 2.0).all(), walkers["mean_speed_mps"]


def _box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ix = np.clip(np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]), 0, None)
    iy = np.clip(np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]), 0, None)
    inter = ix * iy
    area = lambda box: (box[:, 2] - box[:, 0]) * (box[:, 3] - box[:, 1])  # noqa: E731
    return inter / (area(a) + area(b) - inter)


def test_dev_clip_snapshot_walkers_path_and_speed(clip_rows, shared_data):
    """Regression snapshot on the development clip. Each track matched to a ground-truth
    person by box overlap; over the frames they share
    (at least 2 s), the smoothed path and mean speed of people who walk (true speed >= 0.8 m/s)
    are within 15 % of the truth's, while the frame-to-frame sum of the same rows misses by more.
    """
    names = ["frame", "id", "left", "top", "w", "h", "conf", "x", "y", "z"]
    gt = pd.read_csv(shared_data / "clips" / "campus_walk.gt.txt", header=None, names=names)
    gt["frame"] -= 1  # the ground truth counts frames from 1
    gt = gt.assign(gx1=gt["left"], gy1=gt["top"], gx2=gt["left"] + gt["w"], gy2=gt["top"] + gt["h"])
    both = clip_rows.merge(gt, on="frame")
    overlap = _box_iou(
        both[["x1", "y1", "x2", "y2"]].to_numpy(), both[["gx1", "gy1", "gx2", "gy2"]].to_numpy()
    )
    both = both[overlap > 0.5]
    pairs = both.groupby(["track_id", "id"]).size().rename("n").reset_index()
    pairs = pairs.sort_values("n").drop_duplicates("track_id", keep="last")
    checked = 0
    for tid, gid, n in pairs.itertuples(index=False):
        frames = both.loc[(both["track_id"] == tid) & (both["id"] == gid), "frame"]
        if n < 14:  # at least 2 s together
            continue
        ours = clip_rows[(clip_rows["track_id"] == tid) & clip_rows["frame"].isin(frames)]
        true = gt[(gt["id"] == gid) & gt["frame"].isin(frames)]
        truth = track(gid, true["frame"], true["x"], true["y"])
        t = one(people_table(truth), gid)
        if t.mean_speed_mps < 0.8:
            continue
        p = one(people_table(ours), tid)
        assert p.path_length_m == pytest.approx(t.path_length_m, rel=0.15), (tid, gid)
        assert p.mean_speed_mps == pytest.approx(t.mean_speed_mps, rel=0.15), (tid, gid)
        naive = frame_to_frame_path(ours)
        assert abs(naive - t.path_length_m) > abs(p.path_length_m - t.path_length_m)
        checked += 1
    assert checked >= 3, pairs
