"""Pedestrian motion: real ETH/UCY tracks (resampled to 2 Hz), scene splits, synthetic motion.

ETH/UCY files (Social-GAN preprocessing) are tab-separated ``frame ped_id x y`` in metres with one
annotation every 0.4 s (frame ids step by 10). A pedestrian's rows are cut into segments wherever
annotations are missing, and positions are interpolated linearly at any time inside a segment,
which is how 2.5 Hz becomes 2 Hz.

Splits are by whole scene file (:data:`DEFAULT_SPLITS`): a real trajectory, and every window cut
from it, belongs to exactly one split. :func:`scene_windows` and :func:`loso_folds` give the
true-position windows (obs 4 + pred 6 at 2 Hz) for the ETH/UCY leave-one-scene-out evaluation.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError, ResourceError

ANNOTATION_DT = 0.4  # s between ETH/UCY annotations
FRAME_STEP = 10  # frame ids per annotation step
SCENES: tuple[str, ...] = (
    "biwi_eth",
    "biwi_hotel",
    "students001",
    "students003",
    "crowds_zara01",
    "crowds_zara03",
    "uni_examples",
)
# The classic benchmark names of the scene files (crowds_zara02 is not in the shared data).
SCENE_GROUPS: dict[str, tuple[str, ...]] = {
    "eth": ("biwi_eth",),
    "hotel": ("biwi_hotel",),
    "univ": ("students001", "students003"),
    "zara1": ("crowds_zara01",),
}
# Always-training extras in the classic protocol; never held out.
EXTRA_TRAIN_SCENES: tuple[str, ...] = ("crowds_zara03", "uni_examples")
DEFAULT_SPLITS: dict[str, tuple[str, ...]] = {
    "train": ("students001", "students003", "crowds_zara03", "uni_examples"),
    "val": ("crowds_zara01",),
    "test": ("biwi_eth", "biwi_hotel"),
}
SYNTHETIC_SCENE = "synthetic"


@dataclass(frozen=True)
class Track:
    """One contiguous segment of one pedestrian: times ``t`` (n,) s, positions ``xy`` (n, 2) m."""

    scene: str
    ped_id: int
    segment: int
    t: np.ndarray
    xy: np.ndarray

    @property
    def track_id(self) -> str:
        """Globally unique id ``scene:ped_id:segment``."""
        return f"{self.scene}:{self.ped_id}:{self.segment}"

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


def read_scene(path: str | Path) -> list[Track]:
    """Read one ETH/UCY file into contiguous per-pedestrian tracks (segments of >= 2 rows)."""
    path = Path(path)
    try:
        raw = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read ETH/UCY trajectories ({exc})", path) from exc
    if raw.shape[1] != 4:
        raise InputError(f"expected 4 columns frame, ped_id, x, y; got {raw.shape[1]}", path)
    scene = path.stem
    tracks: list[Track] = []
    order = np.lexsort((raw[:, 0], raw[:, 1]))
    raw = raw[order]
    for pid in np.unique(raw[:, 1]):
        rows = raw[raw[:, 1] == pid]
        frames = rows[:, 0]
        cuts = np.flatnonzero(np.diff(frames) != FRAME_STEP) + 1
        for seg, idx in enumerate(np.split(np.arange(len(rows)), cuts)):
            if len(idx) < 2:
                continue
            t = frames[idx] / FRAME_STEP * ANNOTATION_DT
            tracks.append(Track(scene, int(pid), seg, t, rows[idx, 2:4].copy()))
    return tracks


@lru_cache(maxsize=16)
def _read_cached(path: str) -> tuple[Track, ...]:
    return tuple(read_scene(path))


def load_scenes(data_dir: str | Path, scenes: Sequence[str]) -> list[Track]:
    """Tracks of the named scenes from ``data_dir`` (the ``eth_ucy`` folder)."""
    data_dir = Path(data_dir)
    out: list[Track] = []
    for scene in scenes:
        path = data_dir / f"{scene}.txt"
        if not path.is_file():
            raise ResourceError(
                f"ETH/UCY scene {scene!r} not found; pass the eth_ucy folder with --eth-ucy "
                "or use --real-fraction 0 for synthetic motion only",
                path,
            )
        out.extend(_read_cached(str(path.resolve())))
    return out


def resample(track: Track, dt: float = 0.5, offset: float = 0.0) -> np.ndarray:
    """Positions (m, 2) at ``t0 + offset + k·dt`` inside the track, linearly interpolated."""
    times = np.arange(track.t[0] + offset, track.t[-1] + 1e-9, dt)
    return np.stack([np.interp(times, track.t, track.xy[:, i]) for i in (0, 1)], -1)


def scene_windows(
    data_dir: str | Path, scene: str, obs: int = 4, pred: int = 6, dt: float = 0.5, stride: int = 1
) -> tuple[np.ndarray, list[str]]:
    """True-position windows of one scene (or scene group name, e.g. ``"univ"``).

    Returns ``(windows, track_ids)``: windows (M, obs + pred, 2) in metres at 1/dt Hz (2 Hz by
    default), consecutive windows of a track ``stride`` steps apart, and the source track id of
    each window.
    """
    files = SCENE_GROUPS.get(scene, (scene,))
    length = obs + pred
    wins: list[np.ndarray] = []
    ids: list[str] = []
    for track in load_scenes(data_dir, files):
        xy = resample(track, dt)
        for s in range(0, len(xy) - length + 1, stride):
            wins.append(xy[s : s + length])
            ids.append(track.track_id)
    arr = np.stack(wins) if wins else np.zeros((0, length, 2))
    return arr, ids


def loso_folds(
    data_dir: str | Path, obs: int = 4, pred: int = 6, dt: float = 0.5, stride: int = 1
) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    """Leave-one-scene-out folds ``(held_out, train_windows, test_windows)`` over SCENE_GROUPS.

    The training windows come from all other groups plus :data:`EXTRA_TRAIN_SCENES`.
    """
    for held in SCENE_GROUPS:
        test, _ = scene_windows(data_dir, held, obs, pred, dt, stride)
        train = [
            scene_windows(data_dir, g, obs, pred, dt, stride)[0]
            for g in (*SCENE_GROUPS, *EXTRA_TRAIN_SCENES)
            if g != held
        ]
        yield held, np.concatenate(train), test


class TrackPool:
    """Real tracks of some scenes, for fast vectorised sampling of fixed-length windows."""

    def __init__(self, tracks: Sequence[Track], span: float) -> None:
        self.span = float(span)
        keep = [tr for tr in tracks if tr.duration >= self.span]
        if not keep:
            raise InputError(f"no ETH/UCY track lasts {span:.1f} s in the selected scenes")
        self.tracks = keep
        self.scene = np.array([tr.scene for tr in keep])
        self.track_id = np.array([tr.track_id for tr in keep])
        self.t0 = np.array([tr.t[0] for tr in keep])
        slack = np.array([tr.duration for tr in keep]) - self.span
        self.slack = slack
        w = slack + 0.5  # more windows in a longer track
        self.weight = w / w.sum()
        # one sorted time axis: track k lives in [k*BIG, k*BIG + duration]
        self._big = 1e5
        self._t = np.concatenate([tr.t - tr.t[0] + k * self._big for k, tr in enumerate(keep)])
        self._xy = np.concatenate([tr.xy for tr in keep])

    def sample(
        self, rng: np.random.Generator, n: int, steps: int, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``n`` windows of ``steps`` positions ``dt`` apart: xy (n, steps, 2), track index (n,)."""
        k = rng.choice(len(self.tracks), size=n, p=self.weight)
        start = rng.random(n) * self.slack[k]
        q = k[:, None] * self._big + start[:, None] + dt * np.arange(steps)  # (n, steps)
        hi = np.clip(np.searchsorted(self._t, q, side="right"), 1, len(self._t) - 1)
        lo = hi - 1
        t_lo, t_hi = self._t[lo], self._t[hi]
        w = np.clip((q - t_lo) / np.maximum(t_hi - t_lo, 1e-9), 0.0, 1.0)[..., None]
        return (1 - w) * self._xy[lo] + w * self._xy[hi], k


# --- synthetic motion --------------------------------------------------------------------------

MOTION_KINDS: tuple[str, ...] = ("constant", "turn", "stop_start", "speed_change", "standing")


def synthetic_trajectories(
    rng: np.random.Generator, n: int, steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic walks (n, steps, 2) metres starting at the origin, and their kind (n,) index.

    Kinds (:data:`MOTION_KINDS`): constant velocity; a turn of 10–45 °/s from a random step;
    stopping or starting; a speed change; standing (with sway). Heading starts at random.
    """
    kind = rng.choice(len(MOTION_KINDS), size=n, p=[0.3, 0.25, 0.15, 0.1, 0.2])
    base = rng.uniform(0.5, 1.8, (n, 1))
    tt = np.arange(steps)[None, :]
    switch = rng.integers(1, steps - 1, (n, 1))
    speed = np.repeat(base, steps, axis=1)
    # stop (decelerate to 0 over ~1 s) or start (from 0)
    ramp = np.clip((tt - switch) / 2.0, 0.0, 1.0)
    stop = rng.random((n, 1)) < 0.5
    ss = np.where(stop, base * (1 - ramp), base * ramp)
    speed = np.where(kind[:, None] == 2, ss, speed)
    factor = rng.uniform(0.5, 1.6, (n, 1))
    sc = base * (1 + (factor - 1) * ramp)
    speed = np.where(kind[:, None] == 3, sc, speed)
    speed = np.where(kind[:, None] == 4, 0.0, speed)
    speed = np.clip(speed * (1 + rng.normal(0, 0.04, (n, steps))), 0.0, None)
    rate = np.deg2rad(rng.uniform(10, 45, (n, 1))) * rng.choice([-1.0, 1.0], (n, 1))
    yaw_rate = np.where((kind[:, None] == 1) & (tt >= switch), rate, 0.0)
    yaw_rate = yaw_rate + rng.normal(0, np.deg2rad(3), (n, steps))
    heading = rng.uniform(-np.pi, np.pi, (n, 1)) + np.cumsum(yaw_rate * dt, axis=1)
    step = (
        speed[:, :-1, None] * dt * np.stack([np.cos(heading[:, :-1]), np.sin(heading[:, :-1])], -1)
    )
    xy = np.concatenate([np.zeros((n, 1, 2)), np.cumsum(step, axis=1)], axis=1)
    xy = xy + rng.normal(0, 0.015, xy.shape)  # body sway / annotation-like jitter
    return xy, kind


def headings(
    xy: np.ndarray, rng: np.random.Generator, min_speed: float = 0.25, dt: float = 0.5
) -> np.ndarray:
    """Facing direction (N, T) rad: the direction of motion, held while standing still.

    Velocity is the central difference; a person who never moves faces a random direction and
    may turn slowly in place.
    """
    n, t, _ = xy.shape
    v = np.gradient(xy, dt, axis=1)
    spd = np.linalg.norm(v, axis=-1)
    yaw = np.arctan2(v[..., 1], v[..., 0])
    moving = spd > min_speed
    idx = np.where(moving, np.arange(t)[None, :], -1)
    last = np.maximum.accumulate(idx, axis=1)  # most recent moving step
    first = np.where(moving.any(1), moving.argmax(1), 0)
    src = np.where(last >= 0, last, first[:, None])
    out = np.take_along_axis(yaw, src, axis=1)
    never = ~moving.any(1)
    turn = rng.normal(0, np.deg2rad(10), (n, t)).cumsum(1)
    rand = rng.uniform(-np.pi, np.pi, (n, 1)) + turn
    out = np.where(never[:, None], rand, out)
    return np.unwrap(out, axis=1)
