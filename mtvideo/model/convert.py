"""Adapters from other formats into :class:`~mtvideo.model.data.TrajectoryData`.

* :func:`from_kitti_json` - MonoLoco's KITTI ``train.json`` (single frames: ``X``, ``Y``, ``kps``,
  ``K``, ``names``). Its ``K`` list does not line up with the instances, so each instance's
  fx, fy, cx, cy is recovered from ``X`` and ``kps`` by least squares and snapped to the nearest
  listed matrix.
* :func:`from_monotransmotion_json` - the released MonoTransmotion files (one JSON per sequence
  with ``X``, ``Y``, ``kps``, ``K``, ``ego_pose``, ``camera_pose``, ``traj_3d_ego``; poses are
  ``[qw, qx, qy, qz, tx, ty, tz]``, camera in ego, ego in world).
* :func:`load_data` - picks the reader from the path.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from mtvideo.errors import InputError
from mtvideo.model.data import SPLITS, TrajectoryData, read_dataset
from mtvideo.model.geometry import intrinsics_from_normalized, world_yaw_from_rotation_y

#: A level camera: world X = camera x, world Y = camera z (forward), world Z = -camera y (up).
R_LEVEL = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: KITTI's camera height above the road, metres (used to place single frames in a world frame).
KITTI_CAMERA_HEIGHT = 1.65


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as w, x, y, z -> rotation matrices (..., 3, 3)."""
    q = np.asarray(q, np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> quaternions (..., 4) w, x, y, z with w >= 0."""
    R = np.asarray(R, np.float64)
    m = R.reshape(-1, 3, 3)
    out = np.empty((m.shape[0], 4))
    for i, r in enumerate(m):
        t = np.trace(r)
        if t > 0:
            s = 2.0 * np.sqrt(1.0 + t)
            q = [
                0.25 * s,
                (r[2, 1] - r[1, 2]) / s,
                (r[0, 2] - r[2, 0]) / s,
                (r[1, 0] - r[0, 1]) / s,
            ]
        else:
            k = int(np.argmax(np.diag(r)))
            a, b = (k + 1) % 3, (k + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[k, k] - r[a, a] - r[b, b])
            q = np.zeros(4)
            q[0] = (r[b, a] - r[a, b]) / s
            q[1 + k] = 0.25 * s
            q[1 + a] = (r[a, k] + r[k, a]) / s
            q[1 + b] = (r[b, k] + r[k, b]) / s
        q = np.asarray(q)
        out[i] = q if q[0] >= 0 else -q
    return out.reshape((*R.shape[:-2], 4))


def _xyz_from_Y(Y: np.ndarray) -> np.ndarray:
    """Camera-frame centre from MonoLoco labels ``[theta, psi, z, r, ...]``."""
    theta, psi, z, r = Y[..., 0], Y[..., 1], Y[..., 2], Y[..., 3]
    return np.stack([r * np.sin(psi) * np.cos(theta), r * np.cos(psi), z], axis=-1)


def _world_yaw(rotation_y: np.ndarray, R: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return world_yaw_from_rotation_y(torch.as_tensor(rotation_y), torch.as_tensor(R)).numpy()


def _kps_to_keypoints(kps: np.ndarray, path) -> np.ndarray:
    """MonoLoco ``kps`` rows [x(17), y(17), c(17)] with any extra nesting -> (..., 17, 3)."""
    kps = np.asarray(kps, np.float64)
    if kps.shape[-2:] == (3, 17):
        return np.swapaxes(kps, -1, -2)
    if kps.shape[-1] == 51:
        return kps.reshape((*kps.shape[:-1], 17, 3))
    raise InputError(f"'kps' has shape {kps.shape}, expected [..., 3, 17] rows x, y, c", path)


def _load_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", path) from exc
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc.msg}, line {exc.lineno})", path) from exc


def from_kitti_json(path: str | Path, split: str | None = None, doc=None) -> TrajectoryData:
    """MonoLoco KITTI ``train.json`` -> single-frame sequences (T = 1) in a level world frame.

    The world frame is that of a level camera 1.65 m above the ground (KITTI's rig), so BEV
    errors are errors in the camera's x-z plane. ``image_size`` is approximated by twice the
    principal point (the file does not record it).
    """
    path = Path(path)
    if doc is None:
        doc = _load_json(path)
    if not isinstance(doc, dict):
        raise InputError("expected a JSON object with a split key such as 'train'", path)
    keys = [k for k, v in doc.items() if isinstance(v, dict) and "X" in v]
    if split is None:
        if not keys:
            raise InputError("no split with 'X', 'Y', 'kps' found", path)
        split = keys[0]
    if split not in keys:
        raise InputError(f"no split {split!r} (has {', '.join(keys) or 'none'})", path)
    d = doc[split]
    for key in ("X", "Y", "kps"):
        if key not in d:
            raise InputError(f"split {split!r} has no key {key!r}", path)
    X = np.asarray(d["X"], np.float64)
    Y = np.asarray(d["Y"], np.float64)
    kp = _kps_to_keypoints(d["kps"], path).reshape(len(X), 17, 3)
    if X.shape != (len(X), 34) or Y.shape != (len(X), 10):
        raise InputError(f"'X' {X.shape} / 'Y' {Y.shape}: expected (n, 34) and (n, 10)", path)
    listed = np.asarray(d.get("K", []), np.float64).reshape(-1, 3, 3)
    Ks = np.empty((len(X), 3, 3))
    for i in range(len(X)):
        K = intrinsics_from_normalized(X[i], kp[i, :, :2])
        if listed.size:
            err = np.abs(listed - K).max(axis=(1, 2)) / K[0, 0]
            j = int(np.argmin(err))
            if err[j] < 1e-3:
                K = listed[j]
        if not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise InputError(
                f"instance {i}: cannot recover the intrinsics from 'X' and 'kps'", path
            )
        Ks[i] = K
    n = len(X)
    R = np.broadcast_to(R_LEVEL, (n, 1, 3, 3)).copy()
    C = np.broadcast_to([0.0, 0.0, KITTI_CAMERA_HEIGHT], (n, 1, 3)).copy()
    xyz = _xyz_from_Y(Y)[:, None]
    pos = np.einsum("ntij,ntj->nti", R, xyz) + C
    names = np.asarray(d.get("names", [f"{i}" for i in range(n)]), str)
    return TrajectoryData(
        keypoints=kp[:, None],
        K=Ks,
        image_size=np.round(2 * Ks[:, :2, 2]).astype(np.int32),
        R_world_from_cam=R,
        cam_center=C,
        pos_world=pos,
        box_size=Y[:, 4:7],
        yaw_world=_world_yaw(Y[:, None, 9], R),
        valid=np.ones((n, 1), bool),
        scene=np.char.add("kitti/", names),
        source=str(path),
    )


def _official_sequence(doc: dict, path: Path) -> dict[str, np.ndarray]:
    for key in ("Y", "K", "ego_pose", "camera_pose", "traj_3d_ego"):
        if key not in doc:
            raise InputError(f"no key {key!r} (not a MonoTransmotion sequence file?)", path)
    Y = np.asarray(doc["Y"], np.float64)
    T = Y.shape[0]
    K = np.asarray(doc["K"], np.float64).reshape(-1, 3, 3)[0]
    if "kps" in doc and np.size(doc["kps"]):
        kp = _kps_to_keypoints(doc["kps"], path).reshape(T, 17, 3)
    elif "X" in doc:
        X = np.asarray(doc["X"], np.float64).reshape(T, 17, 2) / 10.0
        u = X[..., 0] * K[0, 0] + K[0, 2]
        v = X[..., 1] * K[1, 1] + K[1, 2]
        kp = np.stack([u, v, np.ones_like(u)], -1)
    else:
        raise InputError("no key 'kps' or 'X'", path)
    ego = np.asarray(doc["ego_pose"], np.float64).reshape(T, 7)
    cam = np.asarray(doc["camera_pose"], np.float64).reshape(T, 7)
    R_ego, R_cam = quat_to_matrix(ego[:, :4]), quat_to_matrix(cam[:, :4])
    R = R_ego @ R_cam
    C = np.einsum("tij,tj->ti", R_ego, cam[:, 4:]) + ego[:, 4:]
    pos = np.asarray(doc["traj_3d_ego"], np.float64).reshape(T, -1)[:, :3]
    name = doc.get("names", path.stem)
    if isinstance(name, list):
        name = name[0] if name else path.stem
    return {
        "keypoints": kp,
        "K": K,
        "image_size": np.round(2 * K[:2, 2]).astype(np.int32),
        "R_world_from_cam": R,
        "cam_center": C,
        "pos_world": pos,
        "box_size": np.median(Y[:, 4:7], axis=0),
        "yaw_world": _world_yaw(Y[:, 9], R),
        "valid": np.ones(T, bool),
        "scene": str(name),
    }


def from_monotransmotion_json(path: str | Path) -> TrajectoryData:
    """One released sequence file, or a folder of them (``*.json``, sorted)."""
    path = Path(path)
    files = sorted(path.glob("*.json")) if path.is_dir() else [path]
    if not files:
        raise InputError("no *.json sequence files", path)
    seqs = [_official_sequence(_load_json(f), f) for f in files]
    lengths = {len(s["valid"]) for s in seqs}
    if len(lengths) != 1:
        raise InputError(f"sequences of different lengths {sorted(lengths)}", path)
    arrays = {k: np.stack([s[k] for s in seqs]) for k in seqs[0]}
    return TrajectoryData(**arrays, source=str(path))


def load_data(path: str | Path, split: str = "train") -> TrajectoryData:
    """Read ``path`` whatever its format.

    * a dataset folder (``meta.json`` or split sub-folders of shards): ``path/split``;
    * a released MonoTransmotion folder (``path/split/*.json``, the released code has ``train``
      and ``test``) or a single sequence file;
    * a MonoLoco KITTI ``*.json`` (every split of it; ``split`` picks one if it has several).
    """
    path = Path(path)
    if not path.exists():
        raise InputError("no such file or folder", path)
    if path.is_dir():
        sub = path / split
        if (path / "meta.json").is_file() or any(any((path / s).glob("*.npz")) for s in SPLITS):
            return read_dataset(path, split)
        if sub.is_dir() and any(sub.glob("*.json")):
            return from_monotransmotion_json(sub)
        if any(path.glob("*.json")):
            return from_monotransmotion_json(path)
        if any((path / s).is_dir() and any((path / s).glob("*.json")) for s in SPLITS):
            raise InputError(
                f"released MonoTransmotion folder without a {split}/ split; convert it with "
                "mtvideo.model.convert.convert_released_folder (carves val/ out of train/)",
                path,
            )
        raise InputError("not a dataset folder (no meta.json, shards or JSON files)", path)
    if path.suffix == ".npz":
        from mtvideo.model.data import read_shard

        return read_shard(path)
    if path.suffix != ".json":
        raise InputError("unknown data format; give a dataset folder, .npz or .json", path)
    doc = _load_json(path)
    if (
        isinstance(doc, dict)
        and "ego_pose" not in doc
        and any(isinstance(v, dict) and "X" in v for v in doc.values())
    ):
        return from_kitti_json(path, split if split in doc else None, doc=doc)
    if not isinstance(doc, dict):
        raise InputError("expected a JSON object", path)
    return TrajectoryData(
        **{k: np.asarray(v)[None] for k, v in _official_sequence(doc, path).items()},
        source=str(path),
    )


def split_by_scene(data: TrajectoryData, fraction: float, seed: int = 0):
    """(rest, held_out): about ``fraction`` of the scenes (all their sequences) held out."""
    scenes = np.unique(data.scene)
    rng = np.random.default_rng(seed)
    n_held = max(1, round(fraction * len(scenes))) if len(scenes) > 1 else 0
    held = set(rng.permutation(scenes)[:n_held].tolist())
    mask = np.array([s in held for s in data.scene])
    return data[~mask], data[mask]


def convert_released_folder(
    src: str | Path, dst: str | Path, val_fraction: float = 0.1, seed: int = 0
) -> Path:
    """Released ``src/{train,test}/*.json`` -> our dataset ``dst`` with train/, val/, test/.

    The released data has no validation split; ``val_fraction`` of the training scenes (by the
    sequences' ``names``) become ``val/``, so model selection never looks at ``test/``.
    """
    from mtvideo.model.data import write_dataset

    src = Path(src)
    train = from_monotransmotion_json(src / "train")
    rest, val = split_by_scene(train, val_fraction, seed)
    splits = {"train": rest, "val": val}
    if (src / "test").is_dir():
        splits["test"] = from_monotransmotion_json(src / "test")
    meta = {
        "generator": "released MonoTransmotion JSON",
        "source": str(src),
        "val_fraction": val_fraction,
        "seed": seed,
    }
    return write_dataset(dst, splits, meta=meta)
