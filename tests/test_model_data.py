"""The training-data format, the converters (KITTI train.json, released JSON) and targets."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mtvideo.errors import InputError
from mtvideo.model.batches import prepare
from mtvideo.model.convert import (
    convert_released_folder,
    from_kitti_json,
    from_monotransmotion_json,
    load_data,
    matrix_to_quat,
    quat_to_matrix,
)
from mtvideo.model.data import (
    SCHEMA,
    group_folds,
    mirror,
    pad_steps,
    parse_fold,
    read_dataset,
    read_shard,
    write_dataset,
    write_shard,
)
from mtvideo.model.geometry import (
    allocentric_from_rotation_y,
    normalize_keypoints,
    rotation_y_from_world_yaw,
)
from mtvideo.model.toy import _rot_z, make_toy_dataset


def test_shard_round_trip(tmp_path):
    data = make_toy_dataset(7, seed=1)
    path = write_shard(tmp_path / "train" / "a.npz", data)
    back = read_shard(path)
    for name in SCHEMA:
        np.testing.assert_array_equal(getattr(back, name), getattr(data, name))
    assert back.keypoints.dtype == np.float32 and back.valid.dtype == bool
    with np.load(path) as z:
        assert sorted(z.files) == sorted(SCHEMA)
        assert z["keypoints"].shape == (7, 10, 17, 3)


def test_dataset_round_trip_with_splits(tmp_path):
    parts = {s: make_toy_dataset(n, seed=i) for i, (s, n) in enumerate([("train", 9), ("val", 3)])}
    write_dataset(tmp_path / "ds", parts, meta={"generator": "toy"}, shard_size=4)
    assert len(list((tmp_path / "ds" / "train").glob("*.npz"))) == 3
    train = read_dataset(tmp_path / "ds", "train")
    assert len(train) == 9
    np.testing.assert_array_equal(train.pos_world, parts["train"].pos_world)
    meta = json.loads((tmp_path / "ds" / "meta.json").read_text())
    assert meta["generator"] == "toy" and meta["counts"] == {"train": 9, "val": 3}
    with pytest.raises(InputError, match=r"no test/ folder"):
        read_dataset(tmp_path / "ds", "test")
    assert len(load_data(tmp_path / "ds", "val")) == 3


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda a: a.pop("valid"), "missing arrays \\['valid'\\]"),
        (lambda a: a.update(K=a["K"][:, :2]), "array 'K' has shape"),
        (lambda a: a.update(pos_world=a["pos_world"][:, :5]), "T=5 but other arrays have T=10"),
    ],
)
def test_write_shard_rejects_bad_arrays(tmp_path, change, message):
    arrays = make_toy_dataset(2).arrays()
    change(arrays)
    with pytest.raises(InputError, match=message):
        write_shard(tmp_path / "x.npz", arrays)


def test_read_shard_names_the_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InputError, match=r"bad.npz"):
        read_shard(bad)


def test_quaternion_round_trip():
    R = _rot_z(np.array([0.3, 2.5, -2.9])) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    )
    np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(R)), R, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(np.array([1.0, 0, 0, 0])), np.eye(3))


def _to_official(data, seed=0):
    """Write sequences as the released code's JSON (ego in world, camera in ego)."""
    rng = np.random.default_rng(seed)
    docs = []
    p = prepare(data, zero_missing=False)
    for i in range(len(data)):
        T = data.seq_len
        R, C = data.R_world_from_cam[i].astype(np.float64), data.cam_center[i].astype(np.float64)
        R_ego = _rot_z(rng.uniform(-3, 3, T))
        t_ego = rng.normal(0, 100, (T, 3))
        R_cam = np.einsum("tji,tjk->tik", R_ego, R)
        t_cam = np.einsum("tji,tj->ti", R_ego, C - t_ego)
        tg = p.targets
        xyz = torch.einsum("tji,tj->ti", torch.as_tensor(R), torch.as_tensor(data.pos_world[i] - C))
        ry = rotation_y_from_world_yaw(torch.as_tensor(data.yaw_world[i], dtype=torch.float64),
                                       torch.as_tensor(R))  # fmt: skip
        alpha = allocentric_from_rotation_y(ry, xyz).numpy()
        ry = ry.numpy()
        Y = np.stack(
            [tg.theta[i], tg.psi[i], xyz[:, 2], tg.r[i],
             *np.repeat(data.box_size[i][:, None], T, 1), np.sin(alpha), np.cos(alpha), ry],
            -1,
        )  # fmt: skip
        docs.append(
            {
                "X": p.x[i].tolist(),
                "Y": Y.tolist(),
                "kps": np.swapaxes(data.keypoints[i], 1, 2).tolist(),
                "K": data.K[i].tolist(),
                "ego_pose": np.c_[matrix_to_quat(R_ego), t_ego].tolist(),
                "camera_pose": np.c_[matrix_to_quat(R_cam), t_cam].tolist(),
                "traj_3d_ego": data.pos_world[i].tolist(),
                "names": f"seq{i}",
            }
        )
    return docs


def test_monotransmotion_json_converter_round_trip(tmp_path):
    data = make_toy_dataset(4, seed=2)
    folder = tmp_path / "nusc" / "train"
    folder.mkdir(parents=True)
    for i, doc in enumerate(_to_official(data)):
        (folder / f"{i:03d}.json").write_text(json.dumps(doc))
    back = from_monotransmotion_json(folder)
    np.testing.assert_allclose(back.R_world_from_cam, data.R_world_from_cam, atol=1e-5)
    np.testing.assert_allclose(back.cam_center, data.cam_center, atol=1e-3)
    np.testing.assert_allclose(back.pos_world, data.pos_world, atol=1e-4)
    np.testing.assert_allclose(back.keypoints, data.keypoints, atol=1e-4)
    np.testing.assert_allclose(back.box_size, data.box_size, atol=1e-6)
    # rotation_y is a rotation about the camera's y axis, so with a pitched camera the heading
    # survives the round trip only up to the projection onto the ground (< 1 degree here)
    d = np.angle(np.exp(1j * (back.yaw_world - data.yaw_world)))
    assert np.abs(d).max() < 0.02
    assert len(load_data(tmp_path / "nusc", "train")) == 4  # the released folder layout
    with pytest.raises(InputError, match=r"without a val/ split.*convert_released_folder"):
        load_data(tmp_path / "nusc", "val")
    out = convert_released_folder(tmp_path / "nusc", tmp_path / "ours", val_fraction=0.25)
    train, val = load_data(out, "train"), load_data(out, "val")
    assert len(train) == 3 and len(val) == 1 and set(val.scene).isdisjoint(train.scene)
    # without 'kps', pixels come back from X and K
    doc = _to_official(data[:1])[0]
    del doc["kps"]
    (tmp_path / "one.json").write_text(json.dumps(doc))
    one = load_data(tmp_path / "one.json")
    m = data.keypoints[0, ..., 2] > 0
    np.testing.assert_allclose(
        one.keypoints[0, ..., :2][m], data.keypoints[0, ..., :2][m], atol=1e-3
    )


def test_converter_names_the_missing_key(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps({"Y": [[0] * 10], "K": np.eye(3).tolist()}))
    with pytest.raises(InputError, match=r"s.json.*'ego_pose'"):
        from_monotransmotion_json(tmp_path / "s.json")


def test_kitti_train_json_adapter(shared_data):
    path = shared_data / "kitti_pifpaf" / "train.json"
    data = from_kitti_json(path)
    doc = json.loads(path.read_text())["train"]
    assert len(data) == 331 and data.seq_len == 1
    listed = np.asarray(doc["K"])
    for K in data.K:  # every recovered matrix is one of the listed ones
        assert np.abs(listed - K).max(axis=(1, 2)).min() < 1e-3
    # the recovered K maps kps to X exactly
    x = normalize_keypoints(
        torch.as_tensor(data.keypoints), torch.as_tensor(data.K)[:, None], False
    )
    np.testing.assert_allclose(x[:, 0].numpy(), np.asarray(doc["X"]), atol=1e-3)
    # targets derived from our format reproduce the labels Y
    Y = np.asarray(doc["Y"])
    t = prepare(data).targets
    np.testing.assert_allclose(t.theta[:, 0], Y[:, 0], atol=1e-4)
    np.testing.assert_allclose(t.psi[:, 0], Y[:, 1], atol=1e-4)
    np.testing.assert_allclose(t.r[:, 0], Y[:, 3], rtol=1e-4)
    np.testing.assert_allclose(t.sin_cos[:, 0].numpy(), Y[:, 7:9], atol=2e-3)
    assert len(load_data(path, "test")) == 331  # a single-split file ignores --split


def test_padded_single_frames_localize_as_before(shared_data):
    from mtvideo.model import LocalizerConfig, build_model
    from mtvideo.model.evaluate import localize_prepared

    data = from_kitti_json(shared_data / "kitti_pifpaf" / "train.json")[np.arange(40)]
    padded = pad_steps(data, 10)
    assert padded.seq_len == 10 and padded.valid[:, 1:].sum() == 0
    p = prepare(padded)
    assert not p.detected[:, 1:].any() and not p.targets.valid[:, 1:].any()
    torch.manual_seed(0)
    small = LocalizerConfig(d_model=32, n_layers=1, dim_feedforward=64, head_hidden=64)
    model = build_model(localizer_config=small).eval()
    _, r1 = localize_prepared(model, prepare(data))
    _, r10 = localize_prepared(model, p)
    torch.testing.assert_close(r10[:, 0], r1[:, 0])
    assert pad_steps(data, 1) is data
    with pytest.raises(ValueError):
        pad_steps(padded, 5)


def test_mirrored_kitti_instances_are_the_mirror_image(shared_data):
    data = from_kitti_json(shared_data / "kitti_pifpaf" / "train.json")
    m = mirror(data)
    again = mirror(m)
    for name in SCHEMA:
        if name != "scene":
            np.testing.assert_allclose(getattr(again, name), getattr(data, name), atol=1e-4)
    assert (m.scene == data.scene).all()
    t, tm = prepare(data).targets, prepare(m).targets
    torch.testing.assert_close(tm.r, t.r)
    torch.testing.assert_close(tm.psi, t.psi, atol=1e-5, rtol=0)
    torch.testing.assert_close(tm.theta, np.pi - t.theta, atol=1e-4, rtol=0)
    # pixels mirrored about the principal point, left and right keypoints exchanged
    x = prepare(data).x.reshape(-1, 17, 2)
    xm = prepare(m).x.reshape(-1, 17, 2)
    swap = [0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15]
    torch.testing.assert_close(xm[:, swap, 0], -x[..., 0], atol=1e-4, rtol=0)
    torch.testing.assert_close(xm[:, swap, 1], x[..., 1], atol=1e-4, rtol=0)
    # a camera turned about the vertical cannot be mirrored this way
    arrays = data[np.arange(4)].arrays()
    arrays["R_world_from_cam"] = _rot_z(np.full((4, 1), 0.5)) @ arrays["R_world_from_cam"]
    with pytest.raises(InputError, match="x axis"):
        mirror(type(data)(**arrays))


def test_folds_keep_groups_whole_and_balanced():
    rng = np.random.default_rng(3)
    groups = np.repeat([f"img{i}" for i in range(30)], rng.integers(1, 8, 30))
    folds = group_folds(groups, 5)
    assert set(folds) == set(range(5))
    for g in np.unique(groups):
        assert len(set(folds[groups == g])) == 1
    sizes = np.bincount(folds)
    assert sizes.max() - sizes.min() <= 7
    np.testing.assert_array_equal(group_folds(groups, 5), folds)  # deterministic
    assert parse_fold("1/5") == (0, 5) and parse_fold("5/5") == (4, 5)
    for bad in ("0/5", "6/5", "1/1", "a/b", "3"):
        with pytest.raises(InputError):
            parse_fold(bad)
    with pytest.raises(InputError, match="cannot fill"):
        group_folds(np.array(["a", "a", "b"]), 3)
