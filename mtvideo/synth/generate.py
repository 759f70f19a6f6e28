"""Put it together: people + motion + cameras + detector → training sequences and shards.

One sequence is one person seen by one camera for ``steps`` frames at ``fps``. The person's motion
is a real ETH/UCY window (from the split's scenes only) or a synthetic walk, rotated (and
mirrored) at random and placed so that at a random reference frame they stand inside the
camera's view, 2–40 m away. Sequences with fewer than ``min_valid_steps`` detected frames are
replaced by new draws.

Shard ``i`` of split ``s`` is drawn from ``np.random.default_rng([seed, s, i])``, so the output is
byte-identical for a seed whatever the number of workers.
"""

from __future__ import annotations

import io
import json
import logging
import os
import zipfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from multiprocessing import get_all_start_methods, get_context
from pathlib import Path

import numpy as np

from mtvideo import __version__
from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open, atomic_path
from mtvideo.synth.cameras import Cameras, project, sample_cameras
from mtvideo.synth.detector_noise import NoiseModel, apply_detector
from mtvideo.synth.gait import joint_angles
from mtvideo.synth.skeleton import (
    body_to_world,
    box_size,
    keypoints_body_frame,
    make_bodies,
    sample_heights,
)
from mtvideo.synth.trajectories import (
    DEFAULT_SPLITS,
    SCENES,
    SYNTHETIC_SCENE,
    TrackPool,
    headings,
    load_scenes,
    synthetic_trajectories,
)

log = logging.getLogger(__name__)

GENERATOR_VERSION = "1.0"
SPLITS: tuple[str, ...] = ("train", "val", "test")
KEYS: tuple[str, ...] = (
    "keypoints",
    "K",
    "image_size",
    "R_world_from_cam",
    "cam_center",
    "pos_world",
    "box_size",
    "yaw_world",
    "valid",
    "scene",
)


@dataclass(frozen=True)
class SynthSettings:
    """Everything that shapes the generated data (the single source of defaults)."""

    steps: int = 10
    fps: float = 2.0
    real_fraction: float = 0.6
    split_fractions: tuple[float, float, float] = (0.8, 0.1, 0.1)
    val_scenes: tuple[str, ...] = DEFAULT_SPLITS["val"]
    test_scenes: tuple[str, ...] = DEFAULT_SPLITS["test"]
    min_valid_steps: int = 8
    distance_range: tuple[float, float] = (2.0, 40.0)
    child_fraction: float = 0.15
    shard_size: int = 5000
    noise: NoiseModel = field(default_factory=NoiseModel)

    def __post_init__(self) -> None:
        if not 0.0 <= self.real_fraction <= 1.0:
            raise InputError(f"real_fraction must be in [0, 1], got {self.real_fraction}")
        if not 1 <= self.min_valid_steps <= self.steps:
            raise InputError(f"min_valid_steps must be in 1..{self.steps}")
        unknown = set(self.val_scenes) | set(self.test_scenes)
        if unknown - set(SCENES):
            raise InputError(
                f"unknown ETH/UCY scenes {sorted(unknown - set(SCENES))}; "
                f"known: {', '.join(SCENES)}"
            )
        if set(self.val_scenes) & set(self.test_scenes):
            raise InputError("a scene cannot be both in the validation and the test split")

    def split_scenes(self) -> dict[str, tuple[str, ...]]:
        """Real ETH/UCY scenes of each split; training gets every scene not held out."""
        held = set(self.val_scenes) | set(self.test_scenes)
        train = tuple(s for s in SCENES if s not in held)
        return {"train": train, "val": tuple(self.val_scenes), "test": tuple(self.test_scenes)}

    def split_counts(self, n: int) -> dict[str, int]:
        fr = np.asarray(self.split_fractions, dtype=float)
        fr = fr / fr.sum()
        n_val, n_test = round(n * fr[1]), round(n * fr[2])
        return {"train": n - n_val - n_test, "val": n_val, "test": n_test}


def _horizontal_range(hc, pitch, vhalf, height, rmin, rmax, z_req):
    """Feasible horizontal distances so that the point at height z_req and the head are in the
    vertical view and the 3D distance to the body centre lies in [rmin, rmax]."""
    dz = hc - height / 2
    d_lo = np.sqrt(np.maximum(rmin**2 - dz**2, 0.0))
    d_hi = np.sqrt(np.maximum(rmax**2 - dz**2, 0.0))
    low_edge = pitch + 0.9 * vhalf  # steepest visible ray below the horizon
    drop = hc - z_req
    d_lo = np.maximum(
        d_lo, np.where(low_edge > 1e-3, drop / np.tan(np.maximum(low_edge, 1e-3)), np.inf)
    )
    top_edge = pitch - 0.9 * vhalf
    head_drop = hc - height
    lim = np.where(
        (top_edge > 1e-3) & (head_drop > 0), head_drop / np.tan(np.maximum(top_edge, 1e-3)), np.inf
    )
    d_hi = np.minimum(d_hi, lim)
    return d_lo, d_hi


def _draw_motion(
    rng: np.random.Generator, m: int, settings: SynthSettings, pool: TrackPool | None
) -> tuple[np.ndarray, np.ndarray]:
    """Ground tracks (m, T, 2) and their scene names: a real ETH/UCY window (mirrored half of the
    time) for a ``real_fraction`` of them, a synthetic walk for the rest. The synthetic walks are
    drawn for all ``m`` so that the random stream does not depend on how many are real."""
    T, dt = settings.steps, 1.0 / settings.fps
    real = (rng.random(m) < settings.real_fraction) if pool is not None else np.zeros(m, bool)
    xy, _ = synthetic_trajectories(rng, m, T, dt)
    scene = np.full(m, SYNTHETIC_SCENE, dtype=object)
    if pool is not None and real.any():
        rxy, k = pool.sample(rng, int(real.sum()), T, dt)
        mirror = rng.random(len(rxy)) < 0.5
        rxy[mirror, :, 1] *= -1
        xy[real] = rxy
        scene[real] = pool.scene[k]
    return xy, scene


def _place_in_view(
    rng: np.random.Generator,
    cams: Cameras,
    xy: np.ndarray,
    height: np.ndarray,
    settings: SynthSettings,
    distance: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate and move each track so that at a random reference frame the person stands in the
    camera's view at a feasible distance; returns the world ground track and a feasible mask
    (False where no distance keeps both the feet, or the hips, and the head in view)."""
    m, T = xy.shape[:2]
    t_ref = rng.integers(0, T, m)
    ar = np.arange(m)
    R_ref = cams.R_world_from_cam[ar, t_ref]
    c_ref = cams.cam_center[ar, t_ref]
    fwd = R_ref[:, :, 2]
    cam_yaw = np.arctan2(fwd[:, 1], fwd[:, 0])
    pitch = np.arcsin(np.clip(-fwd[:, 2], -1, 1))
    fx, fy = cams.K[:, 0, 0], cams.K[:, 1, 1]
    hhalf = np.arctan(cams.image_size[:, 0] / 2 / fx)
    vhalf = np.arctan(cams.image_size[:, 1] / 2 / fy)
    z_req = np.where(rng.random(m) < 0.75, 0.0, 0.5 * height)  # feet in view, or only the hips
    rmin, rmax = settings.distance_range
    d_lo, d_hi = _horizontal_range(c_ref[:, 2], pitch, vhalf, height, rmin + 0.3, rmax - 1.0, z_req)
    feasible = d_hi > d_lo
    d = d_lo + rng.random(m) ** 1.25 * np.clip(d_hi - d_lo, 0, None)  # a little more near
    d = np.where(feasible, d, rmin + 5.0)
    if distance is not None:
        d, feasible = np.asarray(distance, dtype=float), np.ones(m, bool)
    bearing = cam_yaw + rng.uniform(-0.85, 0.85, m) * hhalf
    target = c_ref[:, :2] + d[:, None] * np.stack([np.cos(bearing), np.sin(bearing)], -1)
    rot = rng.uniform(-np.pi, np.pi, m)
    cr, sr = np.cos(rot)[:, None], np.sin(rot)[:, None]
    rel = xy - xy[ar, t_ref][:, None, :]
    ground = (
        np.stack([cr * rel[..., 0] - sr * rel[..., 1], sr * rel[..., 0] + cr * rel[..., 1]], -1)
        + target[:, None, :]
    )
    return ground, feasible


def _observe(
    rng: np.random.Generator,
    cams: Cameras,
    kp_world: np.ndarray,
    pos: np.ndarray,
    ground: np.ndarray,
    yaw: np.ndarray,
    height: np.ndarray,
    settings: SynthSettings,
) -> tuple[np.ndarray, np.ndarray]:
    """What the detector reports: noisy 2D keypoints (zero where not valid) and the valid mask
    (detected, in front of the camera and within ``distance_range``). The detector's noise
    depends on the person's pixel height and on which side of the body faces the camera."""
    R, c = cams.R_world_from_cam, cams.cam_center
    uv, depth = project(kp_world, cams.K, R, c)
    _, zc = project(pos[:, :, None, :], cams.K, R, c)
    zc = zc[..., 0]
    h_px = cams.K[:, 1, 1][:, None] * height[:, None] / np.maximum(zc, 1e-3)
    to_cam = c[..., :2] - ground
    to_cam /= np.maximum(np.linalg.norm(to_cam, axis=-1, keepdims=True), 1e-9)
    cy_, sy_ = np.cos(yaw), np.sin(yaw)
    to_cam_body = np.stack(
        [cy_ * to_cam[..., 0] + sy_ * to_cam[..., 1], -sy_ * to_cam[..., 0] + cy_ * to_cam[..., 1]],
        -1,
    )
    kps, detected = apply_detector(
        rng, uv, depth, h_px, cams.image_size, to_cam_body, settings.noise
    )
    rmin, rmax = settings.distance_range
    r = np.linalg.norm(pos - c, axis=-1)
    valid = detected & (zc > 0.5) & (r >= rmin) & (r <= rmax)
    kps[~valid] = 0.0
    return kps, valid


def simulate(
    rng: np.random.Generator,
    m: int,
    settings: SynthSettings,
    pool: TrackPool | None,
    cameras: Cameras | None = None,
    distance: np.ndarray | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Draw ``m`` candidate sequences; returns the arrays (see :data:`KEYS`) and a keep mask.

    ``cameras`` (m sequences) and ``distance`` (m,) — the horizontal distance at the reference
    frame — replace the random rigs and distances (used to mimic a given real setup).
    """
    T, dt = settings.steps, 1.0 / settings.fps
    cams = sample_cameras(rng, m, T, dt) if cameras is None else cameras
    xy, scene = _draw_motion(rng, m, settings, pool)
    height = sample_heights(rng, m, settings.child_fraction)
    bodies = make_bodies(height, rng)
    ground, feasible = _place_in_view(rng, cams, xy, height, settings, distance)
    yaw = headings(ground, rng, dt=dt)
    speed = np.linalg.norm(np.gradient(ground, dt, axis=1), axis=-1)
    ang = joint_angles(rng, bodies, speed, dt)
    kp_world = body_to_world(keypoints_body_frame(bodies, ang), ground, yaw)
    pos = np.concatenate([ground, np.broadcast_to(height[:, None, None] / 2, (m, T, 1))], -1)
    kps, valid = _observe(rng, cams, kp_world, pos, ground, yaw, height, settings)
    keep = feasible & (valid.sum(1) >= settings.min_valid_steps)
    moving = np.clip(speed.mean(1) / 1.3, 0, 1)
    out = {
        "keypoints": kps.astype(np.float32),
        "K": cams.K.astype(np.float32),
        "image_size": cams.image_size.astype(np.int32),
        "R_world_from_cam": cams.R_world_from_cam.astype(np.float32),
        "cam_center": cams.cam_center.astype(np.float32),
        "pos_world": pos.astype(np.float32),
        "box_size": box_size(bodies, rng, moving).astype(np.float32),
        "yaw_world": np.angle(np.exp(1j * yaw)).astype(np.float32),
        "valid": valid,
        "scene": scene.astype(str),
    }
    return out, keep


def generate_batch(
    rng: np.random.Generator, n: int, settings: SynthSettings, pool: TrackPool | None
) -> dict[str, np.ndarray]:
    """Exactly ``n`` kept sequences (arrays keyed by :data:`KEYS`)."""
    parts: list[dict[str, np.ndarray]] = []
    have = 0
    for _ in range(1000):
        if have >= n:
            break
        m = min(int(1.5 * (n - have)) + 16, 3000)  # bounded memory
        arrays, keep = simulate(rng, m, settings, pool)
        parts.append({k: v[keep] for k, v in arrays.items()})
        have += int(keep.sum())
    else:  # pragma: no cover - only with absurd settings
        raise InputError("the settings reject almost every sequence; relax min_valid_steps")
    out = {k: np.concatenate([p[k] for p in parts])[:n] for k in KEYS}
    out["scene"] = out["scene"].astype(
        f"<U{max(1, max((len(s) for s in out['scene']), default=1))}"
    )
    return out


def save_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """Write arrays as a compressed ``.npz`` (readable by ``np.load``), atomically and
    byte-reproducibly (fixed zip timestamps, unlike ``np.savez_compressed``)."""
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for key, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue(), compresslevel=6)


_POOLS: dict[tuple, TrackPool | None] = {}


def _pool_for(eth_ucy: str | None, scenes: tuple[str, ...], settings: SynthSettings):
    if eth_ucy is None or settings.real_fraction == 0 or not scenes:
        return None
    key = (eth_ucy, scenes, settings.steps, settings.fps)
    if key not in _POOLS:
        span = (settings.steps - 1) / settings.fps
        _POOLS[key] = TrackPool(load_scenes(eth_ucy, scenes), span)
    return _POOLS[key]


def _make_shard(job: tuple) -> tuple[str, int]:
    path, seed, split_idx, shard_idx, n, settings, eth_ucy, scenes = job
    rng = np.random.default_rng([seed, split_idx, shard_idx])
    arrays = generate_batch(rng, n, settings, _pool_for(eth_ucy, scenes, settings))
    save_npz(path, arrays)
    return path, n


def _check_inputs(
    out: str | Path, n: int, eth_ucy: str | Path | None, overwrite: bool
) -> tuple[Path, str | None]:
    """Refuse a bad count, an output that is a file or a non-empty folder (unless
    ``overwrite``) and a missing ETH/UCY folder before anything is written; returns the output as
    a Path and the ETH/UCY folder as an absolute path (workers find it from any folder)."""
    if n < 1:
        raise InputError(f"--n must be positive, got {n}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("output exists and is not a folder", out)
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise InputError("output folder is not empty; choose another or pass --overwrite", out)
    if eth_ucy is None:
        return out, None
    eth_ucy = str(Path(eth_ucy).resolve())
    if not Path(eth_ucy).is_dir():
        raise InputError("ETH/UCY folder not found (use --real-fraction 0 to go without)", eth_ucy)
    return out, eth_ucy


def _plan_shards(
    out: Path,
    seed: int,
    settings: SynthSettings,
    eth_ucy: str | None,
    counts: dict[str, int],
    overwrite: bool,
) -> tuple[list[tuple], dict[str, list[str]]]:
    """One job per shard (each carries its own seed triple, so the files do not depend on the
    number of workers) and the shard names of each split; makes the split folders and, with
    ``overwrite``, removes the old shards so none of a previous, larger dataset is left."""
    split_scenes = settings.split_scenes()
    jobs, shards = [], {}
    for si, split in enumerate(SPLITS):
        (out / split).mkdir(parents=True, exist_ok=True)
        if overwrite:
            for old in (out / split).glob("shard-*.npz"):
                old.unlink()
        shards[split] = []
        for i, start in enumerate(range(0, counts[split], settings.shard_size)):
            k = min(settings.shard_size, counts[split] - start)
            name = f"shard-{i:05d}.npz"
            shards[split].append(name)
            jobs.append(
                (str(out / split / name), seed, si, i, k, settings, eth_ucy, split_scenes[split])
            )
    return jobs, shards


def _run_jobs(jobs: list[tuple], workers: int, progress: Callable[[int], None] | None) -> None:
    """Write the shards, in this process or in ``workers`` processes, reporting the number of
    sequences finished after each shard in job order."""
    done = 0
    if workers <= 1 or len(jobs) == 1:
        for job in jobs:
            done += _make_shard(job)[1]
            if progress:
                progress(done)
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context()) as ex:
        for _, k in ex.map(_make_shard, jobs):
            done += k
            if progress:
                progress(done)


def _metadata(
    n: int,
    seed: int,
    settings: SynthSettings,
    real: bool,
    counts: dict[str, int],
    shards: dict[str, list[str]],
) -> dict:
    """The ``meta.json`` content: enough to tell how the dataset was made and to read it back
    (``real`` says whether any ETH/UCY motion was used, else no split lists real scenes)."""
    split_scenes = settings.split_scenes()
    return {
        "format": "mtvideo-synth",
        "generator_version": GENERATOR_VERSION,
        "mtvideo_version": __version__,
        "seed": seed,
        "n": n,
        "steps": settings.steps,
        "fps": settings.fps,
        "counts": counts,
        "shards": shards,
        "splits": {
            s: {
                "real_scenes": list(split_scenes[s]) if real else [],
                "synthetic_scene_id": SYNTHETIC_SCENE,
            }
            for s in SPLITS
        },
        "keys": list(KEYS),
        "settings": _jsonable(asdict(settings)),
    }


def generate_dataset(
    out: str | Path,
    n: int,
    seed: int = 0,
    settings: SynthSettings | None = None,
    eth_ucy: str | Path | None = None,
    workers: int = 1,
    overwrite: bool = False,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """Write a dataset folder ``out`` with ``meta.json`` and ``train/ val/ test/`` shards.

    Args:
        out: output folder; must be empty or absent unless ``overwrite``.
        n: total number of sequences over the three splits.
        seed: random seed (same seed, same settings → identical files).
        settings: generator settings (defaults: :class:`SynthSettings`).
        eth_ucy: folder of the ETH/UCY ``*.txt`` files; None for synthetic motion only.
        workers: processes used to write shards.
        overwrite: replace an existing dataset in ``out``.
        progress: called with the number of sequences finished after each shard.

    Returns:
        The metadata written to ``meta.json``.
    """
    settings = settings or SynthSettings()
    out, eth_ucy = _check_inputs(out, n, eth_ucy, overwrite)
    counts = settings.split_counts(n)
    jobs, shards = _plan_shards(out, seed, settings, eth_ucy, counts, overwrite)
    real = eth_ucy is not None and settings.real_fraction > 0
    if real:  # fail early on missing scenes
        for scenes in settings.split_scenes().values():
            load_scenes(eth_ucy, scenes)
    _run_jobs(jobs, workers, progress)
    meta = _metadata(n, seed, settings, real, counts, shards)
    with atomic_open(out / "meta.json") as fh:
        json.dump(meta, fh, indent=2, sort_keys=True)
        fh.write("\n")
    log.info("wrote %d sequences to %s", n, os.fspath(out))
    return meta


def _mp_context():
    """``fork`` where available: spawned workers would re-import the caller's ``__main__`` (for
    the CLI that is every stage, torch included, ~0.6 GB per worker); the workers only run NumPy
    code of this module and never touch torch, threads or the console."""
    methods = get_all_start_methods()
    return get_context("fork" if "fork" in methods else "spawn")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj
