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
