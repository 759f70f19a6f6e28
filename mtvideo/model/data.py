"""The training-data format (see ``docs/data_format.md``): reader, writer and validation.

A dataset is a folder with ``meta.json`` and split folders ``train/``, ``val/``, ``test/`` of
``*.npz`` shards; every shard holds N sequences of T steps (T = 10 at 2 Hz: 4 observed +
6 future) as the arrays of :data:`SCHEMA`. :class:`TrajectoryData` is the validated in-memory
container; converters from other formats live in :mod:`mtvideo.model.convert`.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open

SPLITS = ("train", "val", "test")

#: name -> (dtype, shape with "N", "T" symbols)
SCHEMA: dict[str, tuple[str, tuple]] = {
    "keypoints": ("float32", ("N", "T", 17, 3)),
    "K": ("float32", ("N", 3, 3)),
    "image_size": ("int32", ("N", 2)),
    "R_world_from_cam": ("float32", ("N", "T", 3, 3)),
    "cam_center": ("float32", ("N", "T", 3)),
    "pos_world": ("float32", ("N", "T", 3)),
    "box_size": ("float32", ("N", 3)),
    "yaw_world": ("float32", ("N", "T")),
    "valid": ("bool", ("N", "T")),
    "scene": ("str", ("N",)),
}


@dataclass(frozen=True, eq=False)
class TrajectoryData:
    """N sequences of T steps, parallel NumPy arrays (shapes in :data:`SCHEMA`).

    Indexing with an int array, slice or boolean mask returns a ``TrajectoryData`` of those
    sequences. ``source`` names where the data came from (used in error messages and in the
    provenance of checkpoints).
    """

    keypoints: np.ndarray
    K: np.ndarray
    image_size: np.ndarray
    R_world_from_cam: np.ndarray
    cam_center: np.ndarray
    pos_world: np.ndarray
    box_size: np.ndarray
    yaw_world: np.ndarray
    valid: np.ndarray
    scene: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        sizes: dict[str, int] = {}
        where = self.source or "<data>"
        for name, (dtype, shape) in SCHEMA.items():
            arr = np.asarray(getattr(self, name))
            arr = arr.astype(str) if dtype == "str" else arr.astype(dtype, copy=False)
            if arr.ndim != len(shape):
                raise InputError(f"array {name!r} has shape {arr.shape}, expected {shape}", where)
            for dim, want in zip(arr.shape, shape, strict=True):
                if isinstance(want, str):
                    if sizes.setdefault(want, dim) != dim:
                        raise InputError(
                            f"array {name!r} has shape {arr.shape}: {want}={dim} but other arrays "
                            f"have {want}={sizes[want]}",
                            where,
                        )
                elif dim != want:
                    raise InputError(
                        f"array {name!r} has shape {arr.shape}, expected {shape}", where
                    )
            object.__setattr__(self, name, arr)
        if sizes.get("T", 1) < 1:
            raise InputError("sequences must have at least one step", where)

    def __len__(self) -> int:
        return int(self.keypoints.shape[0])

    @property
    def seq_len(self) -> int:
        return int(self.keypoints.shape[1])

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in SCHEMA}

    def __getitem__(self, index) -> TrajectoryData:
        if isinstance(index, int | np.integer):
            index = [int(index)]
        return TrajectoryData(**{k: v[index] for k, v in self.arrays().items()}, source=self.source)

    @staticmethod
    def concat(parts: list[TrajectoryData], source: str = "") -> TrajectoryData:
        if not parts:
            raise ValueError("nothing to concatenate")
        arrays = {k: np.concatenate([getattr(p, k) for p in parts]) for k in SCHEMA}
        return TrajectoryData(**arrays, source=source or parts[0].source)


def write_shard(path: str | Path, data: TrajectoryData | Mapping[str, np.ndarray]) -> Path:
    """Validate and write one ``.npz`` shard atomically; returns the path."""
    path = Path(path)
    if path.suffix != ".npz":
        raise InputError("a shard file name must end in .npz", path)
    if not isinstance(data, TrajectoryData):
        missing = [k for k in SCHEMA if k not in data]
        if missing:
            raise InputError(f"shard is missing arrays {missing}", path)
        data = TrajectoryData(**{k: data[k] for k in SCHEMA}, source=str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **data.arrays())
    return path


def read_shard(path: str | Path) -> TrajectoryData:
    """Read and validate one shard."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in SCHEMA if k not in z.files]
            if missing:
                raise InputError(f"shard is missing arrays {missing}", path)
            arrays = {k: z[k] for k in SCHEMA}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(f"not a readable .npz shard ({exc})", path) from exc
    return TrajectoryData(**arrays, source=str(path))


def write_meta(root: str | Path, meta: Mapping) -> Path:
    """Write ``meta.json`` (free-form provenance) atomically."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    with atomic_open(root / "meta.json") as fh:
        json.dump(dict(meta), fh, indent=2, sort_keys=True, default=str)
        fh.write("\n")
    return root / "meta.json"


def read_meta(root: str | Path) -> dict:
    """The dataset's ``meta.json`` ({} if absent)."""
    path = Path(root) / "meta.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc.msg}, line {exc.lineno})", path) from exc


def read_dataset(root: str | Path, split: str = "train") -> TrajectoryData:
    """All shards of ``root/split/`` (sorted by name), concatenated."""
    root = Path(root)
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}; use one of {', '.join(SPLITS)}", root)
    folder = root / split
    if not folder.is_dir():
        raise InputError(f"no {split}/ folder (a dataset has train/, val/, test/)", root)
    shards = sorted(folder.glob("*.npz"))
    if not shards:
        raise InputError("no *.npz shards", folder)
    return TrajectoryData.concat([read_shard(p) for p in shards], source=str(folder))


def write_dataset(
    root: str | Path,
    splits: Mapping[str, TrajectoryData],
    meta: Mapping | None = None,
    shard_size: int = 4096,
) -> Path:
    """Write a whole dataset folder: ``meta.json`` and the given splits in shards."""
    root = Path(root)
    counts = {}
    for split, data in splits.items():
        if split not in SPLITS:
            raise InputError(f"unknown split {split!r}", root)
        for i, start in enumerate(range(0, max(len(data), 1), shard_size)):
            write_shard(root / split / f"shard-{i:05d}.npz", data[start : start + shard_size])
        counts[split] = len(data)
    write_meta(root, {**(meta or {}), "counts": counts})
    return root


def field_names() -> list[str]:
    """The array names of the format, in order."""
    return [f.name for f in fields(TrajectoryData) if f.name in SCHEMA]


def pad_steps(data: TrajectoryData, steps: int) -> TrajectoryData:
    """``data`` with its sequences lengthened to ``steps`` by missing steps at the end (not
    detected, no truth, no camera pose), e.g. KITTI's single frames beside 10-step sequences.

    A causal localizer gives the first steps the same estimate either way: later steps are
    hidden from them, and missing steps from every step."""
    T = data.seq_len
    if steps < T:
        raise ValueError(f"cannot pad {T}-step sequences to {steps}")
    if steps == T:
        return data
    extra = steps - T

    def pad(a: np.ndarray, value) -> np.ndarray:
        widths = [(0, 0), (0, extra)] + [(0, 0)] * (a.ndim - 2)
        return np.pad(a, widths, constant_values=value)

    return TrajectoryData(
        keypoints=pad(data.keypoints, 0.0),
        K=data.K,
        image_size=data.image_size,
        R_world_from_cam=pad(data.R_world_from_cam, np.nan),
        cam_center=pad(data.cam_center, np.nan),
        pos_world=pad(data.pos_world, np.nan),
        box_size=data.box_size,
        yaw_world=pad(data.yaw_world, np.nan),
        valid=pad(data.valid, False),
        scene=data.scene,
        source=data.source,
    )


def _flip_index() -> np.ndarray:
    from mtvideo.pose.types import COCO_KEYPOINTS

    names = list(COCO_KEYPOINTS)
    other = {"left": "right", "right": "left"}
    idx = []
    for name in names:
        side, _, part = name.partition("_")
        idx.append(names.index(f"{other[side]}_{part}") if side in other else names.index(name))
    return np.array(idx)


def mirror(data: TrajectoryData) -> TrajectoryData:
    """Horizontally mirrored copies (about the principal point's column), as MonoLoco augments
    KITTI: pixels u -> 2 c_x - u with left and right keypoints swapped, the person mirrored
    across the camera's y-z plane, the facing direction turned accordingly. Only for cameras
    whose x axis is the world X axis (level rigs such as KITTI's frame, ``R_LEVEL``) and K
    without skew; other data is refused."""
    R = np.asarray(data.R_world_from_cam, np.float64)
    ok = np.isfinite(R).all((-2, -1))
    ex = np.array([1.0, 0.0, 0.0])
    level = np.allclose(R[ok][:, :, 0], ex, atol=1e-6) & np.allclose(R[ok][:, 0, :], ex, atol=1e-6)
    if not level or np.abs(data.K[:, 0, 1]).max() > 0:
        raise InputError("mirroring needs cameras whose x axis is the world X axis", data.source)
    kps = np.array(data.keypoints, np.float32)[:, :, _flip_index()]
    stored = (kps != 0).any(-1)  # a missing keypoint stored as (0, 0, 0) stays so
    cx = data.K[:, None, None, 0, 2]
    kps[..., 0] = np.where(stored, 2 * cx - kps[..., 0], kps[..., 0])
    pos = np.array(data.pos_world, np.float32)
    pos[..., 0] = 2 * data.cam_center[..., 0] - pos[..., 0]
    yaw = np.pi - np.asarray(data.yaw_world, np.float64)
    yaw = np.where(yaw > np.pi, yaw - 2 * np.pi, yaw)
    arrays = data.arrays()
    arrays.update(keypoints=kps, pos_world=pos, yaw_world=yaw.astype(np.float32))
    return TrajectoryData(**arrays, source=data.source)


def parse_fold(text: str) -> tuple[int, int]:
    """``"I/K"`` (1 <= I <= K, K >= 2) -> (I - 1, K)."""
    try:
        i, k = (int(v) for v in text.split("/"))
    except ValueError:
        raise InputError(f"a fold is written I/K, e.g. 1/5, got {text!r}") from None
    if k < 2 or not 1 <= i <= k:
        raise InputError(f"fold {text!r}: need K >= 2 and 1 <= I <= K")
    return i - 1, k


def group_folds(groups: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """Fold index (0 .. k-1) of each item, every group (e.g. KITTI's image ``names``, the
    ``scene``) wholly in one fold: groups are shuffled (seeded), then dealt out so that folds
    hold about the same number of items (largest groups first)."""
    groups = np.asarray(groups).astype(str)
    names, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    if len(names) < k:
        raise InputError(f"{len(names)} groups cannot fill {k} folds")
    order = np.random.default_rng(seed).permutation(len(names))
    order = order[np.argsort(-counts[order], kind="stable")]
    load = np.zeros(k, np.int64)
    fold_of = np.empty(len(names), np.int64)
    for g in order:
        f = int(np.argmin(load))
        fold_of[g] = f
        load[f] += counts[g]
    return fold_of[inverse]
