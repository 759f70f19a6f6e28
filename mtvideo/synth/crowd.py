"""Crowds of real walkers in front of one static camera: the self-calibration's generalization
test (``benchmarks/calibration.py --sim``).

Unlike :func:`mtvideo.synth.simulated_crowd.simulated_crowd` (synthetic walks, everyone present
for the whole clip), every person here walks a real ETH/UCY track (all seven scene files, with
their own speeds, turns and stops; people who stand come from the same files and from an explicit
share of standers) and is in the clip for a window of it only, as people pass through a real
view. The keypoints go through the detector model of :mod:`mtvideo.synth.detector_noise` and then
through the camera's lens (radial ``k1``; barrel below 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from mtvideo.calibration.geometry import focal_from_hfov
from mtvideo.camera import Camera
from mtvideo.pose.types import Person
from mtvideo.synth.cameras import Cameras, rotation_world_from_cam
from mtvideo.synth.detector_noise import NoiseModel
from mtvideo.synth.generate import SynthSettings, simulate
from mtvideo.synth.simulated_crowd import Crowd
from mtvideo.synth.trajectories import SCENES, Track, TrackPool, load_scenes

#: Seconds of a real track that one person spends in the clip (a pass through the view).
VISIBLE_S = 8.0
#: Share of people who stand still for their whole window (on top of the slow and stopping
#: walkers that the real tracks already hold).
STANDING_FRACTION = 0.1


@dataclass(frozen=True)
class Motion:
    """How much the crowd moves: the share of people who stand still for their whole window,
    and a factor on every walker's displacement from where the window starts (below 1: slow
    walkers, real turns and stops kept). The defaults are the generalization test's crowd."""

    standing_fraction: float = STANDING_FRACTION
    speed_scale: float = 1.0


@dataclass(frozen=True)
class CrowdCamera:
    """One simulated static camera and the size of its crowd."""

    height_m: float
    pitch_deg: float
    roll_deg: float
    hfov_deg: float
    k1: float
    n_people: int
    image_size: tuple[int, int] = (1280, 720)
    #: the principal point's offset from the image centre, as shares of the width and height
    #: (real calibrations put it a few per cent off; the self-calibration assumes the centre)
    principal_offset: tuple[float, float] = (0.0, 0.0)

    def camera(self) -> Camera:
        """The true camera (looking along +Y from above the origin, as the self frame)."""
        w, h = self.image_size
        f = focal_from_hfov(self.hfov_deg, w)
        cx, cy = w * (0.5 + self.principal_offset[0]), h * (0.5 + self.principal_offset[1])
        K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
        R = rotation_world_from_cam(
            np.array(math.pi / 2),
            np.array(math.radians(self.pitch_deg)),
            np.array(math.radians(self.roll_deg)),
        )
        dist = np.array([self.k1, 0.0, 0.0, 0.0, 0.0]) if self.k1 else None
        return Camera(
            K=K,
            R_world_from_cam=R,
            center_world=np.array([0.0, 0.0, self.height_m]),
            dist=dist,
            image_size=(w, h),
            source="simulated",
        )


@lru_cache(maxsize=4)
def track_pool(eth_ucy: str, span_s: float) -> TrackPool:
    """Every ETH/UCY track of at least ``span_s`` seconds (one process reads the files once)."""
    tracks = load_scenes(eth_ucy, SCENES)
    return TrackPool(tracks, span_s)


def _standing(rng: np.random.Generator, n: int, steps: int) -> np.ndarray:
    """(n, steps, 2) people who stand: a centimetre-scale sway about one spot."""
    sway = rng.normal(0.0, 0.01, (n, steps, 2))
    return np.cumsum(sway, axis=1) * 0.3


def _windows(
    rng: np.random.Generator, pool: TrackPool, n: int, steps: int, dt: float, motion: Motion
) -> list[Track]:
    """``n`` motions of ``steps`` positions as tracks (real windows, some standers; the walks
    slowed by ``motion.speed_scale`` about their first position)."""
    xy, _ = pool.sample(rng, n, steps, dt)
    if motion.speed_scale != 1.0:
        xy = xy[:, :1] + motion.speed_scale * (xy - xy[:, :1])
    stand = rng.random(n) < motion.standing_fraction
    xy[stand] = xy[stand, :1] + _standing(rng, int(stand.sum()), steps)
    t = np.arange(steps) * dt
    return [Track("crowd", i, 0, t, xy[i]) for i in range(n)]


def _detect(
    rng: np.random.Generator,
    cam: CrowdCamera,
    pool: TrackPool,
    steps: int,
    fps: float,
    noise: NoiseModel,
    child_fraction: float,
    motion: Motion,
) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints (m, steps, 17, 3) of candidate people on their own windows, and statures."""
    camera = cam.camera()
    m = 2 * cam.n_people + 8
    settings = SynthSettings(
        steps=steps,
        fps=fps,
        real_fraction=1.0,
        min_valid_steps=max(1, steps // 2),
        distance_range=(2.0, 120.0),
        child_fraction=child_fraction,
        noise=noise,
    )
    w, h = cam.image_size
    cams = Cameras(
        K=np.repeat(camera.K[None], m, 0),
        image_size=np.repeat(np.array([[w, h]], np.int32), m, 0),
        R_world_from_cam=np.broadcast_to(camera.R_world_from_cam, (m, steps, 3, 3)).copy(),
        cam_center=np.broadcast_to(camera.center_world, (m, steps, 3)).copy(),
        kind=np.full(m, 3),
    )
    dt = 1.0 / fps  # the span as the windows' own times give it (29 / 7 > 29 * (1 / 7))
    walks = TrackPool(_windows(rng, pool, m, steps, dt, motion), (steps - 1) * dt)
    arrays, keep = simulate(rng, m, settings, walks, cameras=cams)
    return arrays["keypoints"][keep], arrays["box_size"][keep, 0]


def _distort(kps: np.ndarray, K: np.ndarray, k1: float) -> np.ndarray:
    """Pinhole keypoints through a radial lens (OpenCV's model, first coefficient only). A
    strong barrel lens folds back beyond ``r² = -1/(3 k1)``: a keypoint there is not seen (the
    model would fold it back into the image, where no real lens puts it)."""
    if not k1:
        return kps
    centre, f = K[:2, 2], K[0, 0]
    xy = (kps[..., :2] - centre) / f
    r2 = np.sum(xy**2, axis=-1, keepdims=True)
    out = kps.copy()
    out[..., :2] = centre + f * xy * (1.0 + k1 * r2)
    seen = (kps[..., 2] > 0) & (k1 > 0 or r2[..., 0] < -1.0 / (3.0 * k1))
    out[~seen] = 0.0
    return out


def real_crowd(
    rng: np.random.Generator,
    cam: CrowdCamera,
    eth_ucy: str,
    frames: int = 40,
    fps: float = 2.0,
    noise: NoiseModel | None = None,
    child_fraction: float = 0.15,
    motion: Motion | None = None,
) -> Crowd | None:
    """``cam.n_people`` real walkers, each in view for :data:`VISIBLE_S` of the ``frames``-frame
    clip from a random start (``motion``: how many stand, how slowly the others walk); None when
    the camera cannot see that many whole people (a steep camera so low that adults do not fit
    in its view)."""
    steps = min(frames, round(VISIBLE_S * fps))
    pool = track_pool(str(eth_ucy), (steps - 1) / fps)
    found: list[np.ndarray] = []
    statures: list[np.ndarray] = []
    for _ in range(8):
        if sum(len(k) for k in found) >= cam.n_people:
            break
        kps, h = _detect(
            rng, cam, pool, steps, fps, noise or NoiseModel(), child_fraction, motion or Motion()
        )
        found.append(kps)
        statures.append(h)
    kps = np.concatenate(found)[: cam.n_people]
    if len(kps) < cam.n_people:
        return None
    camera = cam.camera()
    kps = _distort(kps, camera.K, cam.k1)
    start = rng.integers(0, frames - steps + 1, len(kps))
    out: list[tuple[float, list[Person]]] = []
    for t in range(frames):
        people = []
        for i in np.flatnonzero((start <= t) & (t < start + steps)):
            k = kps[i, t - start[i]]
            seen = k[:, 2] > 0
            if seen.sum() < 5:
                continue
            box = np.r_[k[seen, :2].min(0), k[seen, :2].max(0)]
            people.append(Person(keypoints=k, bbox=box, score=0.9))
        out.append((t / fps, people))
    return Crowd(
        frames=out,
        camera=camera,
        statures=np.concatenate(statures)[: cam.n_people],
        image_size=cam.image_size,
    )


def draw_cameras(
    rng: np.random.Generator,
    n: int,
    people: tuple[int, ...] | tuple[int, int],
    people_choices: bool,
    lens_fraction: float,
    level: int = 0,
) -> list[CrowdCamera]:
    """The issue's mix: FOV 30–90°, height 3–15 m, pitch 5–45°, roll −5…5°, a barrel lens
    (k1 −0.3…−0.02) on ``lens_fraction`` of them, crowds drawn from ``people`` (a range
    ``(lo, hi)``, or the listed counts when ``people_choices``); then ``level`` nearly level
    cameras (pitch −1…2°), which must fall back."""
    out = []
    for i in range(n + level):
        hfov = float(rng.uniform(30.0, 90.0))
        height = float(rng.uniform(3.0, 15.0))
        pitch = float(rng.uniform(5.0, 45.0)) if i < n else float(rng.uniform(-1.0, 2.0))
        roll = float(rng.uniform(-5.0, 5.0))
        k1 = float(rng.uniform(-0.3, -0.02)) if rng.random() < lens_fraction else 0.0
        if people_choices:
            count = int(rng.choice(people))
        else:
            count = int(rng.integers(people[0], people[1] + 1))
        out.append(CrowdCamera(height, pitch, roll, hfov, k1, count))
    return out
