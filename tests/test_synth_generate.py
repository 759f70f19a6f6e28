"""The generated dataset: format, determinism, camera consistency, split hygiene, plausibility."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mtvideo.errors import InputError
from mtvideo.synth.generate import KEYS, SynthSettings, generate_batch, generate_dataset
from mtvideo.synth.trajectories import DEFAULT_SPLITS, SYNTHETIC_SCENE, TrackPool, load_scenes

SMALL = SynthSettings(shard_size=150)


@pytest.fixture(scope="module")
def batch(shared_data):
    pool = TrackPool(load_scenes(shared_data / "eth_ucy", DEFAULT_SPLITS["train"]), 4.5)
    return generate_batch(np.random.default_rng(7), 3000, SynthSettings(), pool)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, shared_data):
    out = tmp_path_factory.mktemp("synth") / "ds"
    generate_dataset(out, 600, seed=5, settings=SMALL, eth_ucy=shared_data / "eth_ucy")
    return out


def _load(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_format(batch):
    n = 3000
    shapes = {
        "keypoints": ((n, 10, 17, 3), np.float32),
        "K": ((n, 3, 3), np.float32),
        "image_size": ((n, 2), np.int32),
        "R_world_from_cam": ((n, 10, 3, 3), np.float32),
        "cam_center": ((n, 10, 3), np.float32),
        "pos_world": ((n, 10, 3), np.float32),
        "box_size": ((n, 3), np.float32),
        "yaw_world": ((n, 10), np.float32),
        "valid": ((n, 10), np.bool_),
    }
    for key, (shape, dtype) in shapes.items():
        assert batch[key].shape == shape and batch[key].dtype == dtype, key
    assert batch["scene"].dtype.kind == "U" and batch["scene"].shape == (n,)
    for key in KEYS[:-1]:
        assert np.isfinite(batch[key]).all(), key
    c = batch["keypoints"][..., 2]
    assert c.min() >= 0 and c.max() <= 1
    missing = c == 0
    assert (batch["keypoints"][..., :2][missing] == 0).all()
    assert (batch["keypoints"][~batch["valid"]] == 0).all()
    assert (batch["valid"].sum(1) >= SynthSettings().min_valid_steps).all()


def test_dataset_folder_and_meta(dataset):
    meta = json.loads((dataset / "meta.json").read_text())
    assert meta["seed"] == 5 and meta["counts"] == {"train": 480, "val": 60, "test": 60}
    for split in ("train", "val", "test"):
        files = sorted((dataset / split).glob("*.npz"))
        assert [f.name for f in files] == meta["shards"][split]
        assert sum(len(_load(f)["valid"]) for f in files) == meta["counts"][split]
        assert set(_load(files[0])) == set(KEYS)
        assert meta["splits"][split]["real_scenes"] == list(DEFAULT_SPLITS[split])
    assert not list(dataset.rglob(".*part*"))  # no temporary files left


def test_deterministic_for_a_seed_whatever_the_workers(dataset, tmp_path, shared_data):
    again = tmp_path / "again"
    generate_dataset(again, 600, seed=5, settings=SMALL, eth_ucy=shared_data / "eth_ucy", workers=2)
    for f in sorted(dataset.rglob("*")):
        if f.is_file():
            assert (again / f.relative_to(dataset)).read_bytes() == f.read_bytes(), f.name
    other = tmp_path / "other"
    generate_dataset(other, 600, seed=6, settings=SMALL, eth_ucy=shared_data / "eth_ucy")
    a = _load(dataset / "train" / "shard-00000.npz")["pos_world"]
    b = _load(other / "train" / "shard-00000.npz")["pos_world"]
    assert not np.array_equal(a, b)


def test_splits_do_not_leak(dataset):
    real = {}
    for split in ("train", "val", "test"):
        scenes = np.concatenate([_load(f)["scene"] for f in (dataset / split).glob("*.npz")])
        real[split] = set(scenes) - {SYNTHETIC_SCENE}
        assert real[split] <= set(DEFAULT_SPLITS[split]), split
        assert real[split], f"no real motion in {split}"
    assert not real["train"] & real["val"] and not real["train"] & real["test"]
    assert not real["val"] & real["test"]


def test_projections_agree_with_the_camera_model(batch):
    K = batch["K"].astype(float)
    R = batch["R_world_from_cam"].astype(float)
    c = batch["cam_center"].astype(float)
    X = batch["pos_world"].astype(float)
    xc = np.einsum("ntji,ntj->nti", R, X - c)  # R^T (X - c)
    valid = batch["valid"]
    assert (xc[..., 2][valid] > 0.5).all()  # in front of the camera
    u = K[:, None, 0, 0] * xc[..., 0] / xc[..., 2] + K[:, None, 0, 2]
    v = K[:, None, 1, 1] * xc[..., 1] / xc[..., 2] + K[:, None, 1, 2]
    h_px = K[:, None, 1, 1] * batch["box_size"][:, None, 0] / xc[..., 2]
    w, h = batch["image_size"][:, None, 0], batch["image_size"][:, None, 1]
    inside = (u > -0.5 * h_px) & (u < w + 0.5 * h_px) & (v > -0.5 * h_px) & (v < h + 0.5 * h_px)
    assert inside[valid].all()
    assert ((u >= 0) & (u < w) & (v >= 0) & (v < h))[valid].mean() > 0.97
    kps = batch["keypoints"]
    present = kps[..., 2] > 0
    # detected keypoints lie in the image, or at most a little beyond its border
    mg = 0.15 * h_px[..., None]
    x, y = kps[..., 0], kps[..., 1]
    assert ((x >= -mg) & (x < w[..., None] + mg) & (y >= -mg) & (y < h[..., None] + mg))[
        present
    ].all()
    assert ((x >= 0) & (x < w[..., None]) & (y >= 0) & (y < h[..., None]))[present].mean() > 0.98
    # the detected keypoints sit on the person: their median is near the projected centre
    kv, pv = kps[valid], present[valid]
    med_u = np.nanmedian(np.where(pv, kv[..., 0], np.nan), axis=-1)
    med_v = np.nanmedian(np.where(pv, kv[..., 1], np.nan), axis=-1)
    err = np.hypot(med_u - u[valid], med_v - v[valid]) / h_px[valid]
    assert np.median(err) < 0.15 and np.percentile(err, 99) < 0.5
    # keypoint extent matches the pixel height f·H/z of a person of that size
    full = pv.sum(-1) == 17
    ratio = np.ptp(kv[full][..., 1], axis=-1) / h_px[valid][full]
    assert 0.7 < np.median(ratio) < 0.95


def test_people_are_plausible(batch):
    hwl = batch["box_size"]
    assert hwl[:, 0].min() >= 1.1 - 1e-6 and hwl[:, 0].max() <= 2.0 + 1e-6
    assert (hwl[:, 1:] > 0.2).all() and (hwl[:, 1:] < 1.2).all()
    np.testing.assert_allclose(
        batch["pos_world"][..., 2], np.repeat(hwl[:, None, 0] / 2, 10, 1), rtol=1e-6
    )
    r = np.linalg.norm(batch["pos_world"] - batch["cam_center"], axis=-1)[batch["valid"]]
    assert r.min() >= 2.0 and r.max() <= 40.0
    for lo, hi in ((2, 10), (10, 20), (20, 30), (30, 40)):
        assert ((r >= lo) & (r < hi)).mean() > 0.1, (lo, hi)
    step = np.linalg.norm(np.diff(batch["pos_world"][..., :2], axis=1), axis=-1) / 0.5
    assert np.percentile(step, 99) < 3.0  # walking, not teleporting
    scenes, counts = np.unique(batch["scene"], return_counts=True)
    share = dict(zip(scenes, counts / counts.sum(), strict=True))
    assert 0.3 < share[SYNTHETIC_SCENE] < 0.5


def test_refuses_to_overwrite(dataset):
    with pytest.raises(InputError, match="not empty"):
        generate_dataset(dataset, 10, settings=SMALL)


def test_reads_back_through_the_model_data_module(dataset):
    from mtvideo.model import data

    for split in ("train", "val", "test"):
        d = data.read_dataset(dataset, split)
        assert len(d) == json.loads((dataset / "meta.json").read_text())["counts"][split]
