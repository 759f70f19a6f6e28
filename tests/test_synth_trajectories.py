"""Real ETH/UCY motion: reading, 2 Hz resampling, scene splits, leave-one-scene-out windows."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.synth.trajectories import (
    DEFAULT_SPLITS,
    SCENE_GROUPS,
    SCENES,
    Track,
    TrackPool,
    headings,
    load_scenes,
    loso_folds,
    read_scene,
    resample,
    scene_windows,
    synthetic_trajectories,
)


@pytest.fixture(scope="module")
def eth_ucy(shared_data):
    return shared_data / "eth_ucy"


def test_default_splits_partition_the_scenes():
    parts = [set(v) for v in DEFAULT_SPLITS.values()]
    assert set().union(*parts) == set(SCENES)
    assert sum(len(p) for p in parts) == len(SCENES)  # each scene in exactly one split


def test_no_real_trajectory_in_two_splits(eth_ucy):
    ids = {s: {t.track_id for t in load_scenes(eth_ucy, sc)} for s, sc in DEFAULT_SPLITS.items()}
    assert all(ids.values())
    assert not ids["train"] & ids["val"]
    assert not ids["train"] & ids["test"]
    assert not ids["val"] & ids["test"]
    # and no identical coordinates sneak across splits (the same walk under another id)
    pts = {
        s: {tuple(np.round(p, 3)) for t in load_scenes(eth_ucy, sc) for p in t.xy}
        for s, sc in DEFAULT_SPLITS.items()
    }
    assert len(pts["train"] & pts["test"]) < 0.001 * len(pts["test"])


def test_read_scene_splits_gaps(tmp_path):
    f = tmp_path / "toy.txt"
    f.write_text(
        "0\t1\t0.0\t0.0\n10\t1\t0.4\t0.0\n20\t1\t0.8\t0.0\n50\t1\t2.0\t0.0\n60\t1\t2.4\t0.0\n"
    )
    tracks = read_scene(f)
    assert [len(t.t) for t in tracks] == [3, 2]
    np.testing.assert_allclose(tracks[0].t, [0.0, 0.4, 0.8])


def test_resample_to_2hz_is_linear_interpolation():
    tr = Track(
        "toy", 1, 0, np.arange(0, 4.01, 0.4), np.stack([np.arange(11) * 0.5, np.zeros(11)], 1)
    )
    xy = resample(tr, 0.5)  # 1.25 m/s along x
    np.testing.assert_allclose(np.diff(xy[:, 0]), 0.625)
    assert len(xy) == 9


def test_scene_windows_and_loso(eth_ucy):
    win, ids = scene_windows(eth_ucy, "hotel")
    assert win.shape[1:] == (10, 2) and len(win) == len(ids) > 100
    speed = np.linalg.norm(np.diff(win, axis=1), axis=-1) / 0.5
    assert 0.1 < np.median(speed) < 2.0 and speed.max() < 5.0
    totals = {
        g: len(scene_windows(eth_ucy, g)[0])
        for g in (*SCENE_GROUPS, "crowds_zara03", "uni_examples")
    }
    folds = list(loso_folds(eth_ucy))
    assert [f[0] for f in folds] == list(SCENE_GROUPS)
    for held, train, test in folds:
        assert len(test) == totals[held]
        assert len(train) == sum(totals.values()) - totals[held]


def test_track_pool_samples_inside_tracks(eth_ucy):
    pool = TrackPool(load_scenes(eth_ucy, ("biwi_hotel",)), span=4.5)
    rng = np.random.default_rng(0)
    xy, k = pool.sample(rng, 2000, 10, 0.5)
    assert xy.shape == (2000, 10, 2) and np.isfinite(xy).all()
    step = np.linalg.norm(np.diff(xy, axis=1), axis=-1)
    assert step.max() < 2.5  # no jumps between tracks
    # every sampled point lies on (the interpolation of) its own track
    for i in range(0, 2000, 97):
        tr = pool.tracks[k[i]]
        d = np.linalg.norm(tr.xy[None] - xy[i][:, None], axis=-1).min(1)
        assert d.max() < 1.0


def test_synthetic_motion_kinds_and_headings():
    rng = np.random.default_rng(2)
    xy, kind = synthetic_trajectories(rng, 3000, 10, 0.5)
    speed = np.linalg.norm(np.diff(xy, axis=1), axis=-1) / 0.5
    assert np.median(speed[kind == 0]) > 0.5 and speed[kind == 4].max() < 0.2
    assert speed.max() < 3.5
    yaw = headings(xy, rng)
    v = np.gradient(xy, 0.5, axis=1)
    moving = np.linalg.norm(v, axis=-1) > 0.5
    diff = np.angle(np.exp(1j * (yaw - np.arctan2(v[..., 1], v[..., 0]))))
    assert np.abs(diff[moving]).max() < 1e-6  # facing the direction of motion
