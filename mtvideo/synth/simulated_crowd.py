"""Simulated crowds with known cameras, for the calibration's tests and error tables.

A crowd is ``n_people`` of the simulator's people (adults and 15 % children, real gait, the
calibrated detector noise model of :mod:`mtvideo.synth.detector_noise`) walking in front of one
static camera, seen for ``frames`` frames: what the pipeline hands :func:`self_calibrate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mtvideo.calibration.geometry import focal_from_hfov
from mtvideo.camera import Camera
from mtvideo.pose.types import Person
from mtvideo.synth.cameras import Cameras, rotation_world_from_cam
from mtvideo.synth.detector_noise import NoiseModel
from mtvideo.synth.generate import SynthSettings, simulate


@dataclass(frozen=True)
class Crowd:
    """A simulated clip: the frames as the pipeline gives them, the true camera, the statures."""

    frames: list[tuple[float, list[Person]]]
    camera: Camera
    statures: np.ndarray
    image_size: tuple[int, int]


def simulated_crowd(
    rng: np.random.Generator,
    height_m: float,
    pitch_deg: float,
    roll_deg: float,
    hfov_deg: float,
    n_people: int = 20,
    frames: int = 40,
    fps: float = 2.0,
    image_size: tuple[int, int] = (1280, 720),
    child_fraction: float = 0.15,
    noise: NoiseModel | None = None,
    k1: float = 0.0,
) -> Crowd:
    """``n_people`` walkers seen by a static camera looking along +Y (the self frame), through
    a lens with radial distortion ``k1`` (OpenCV's first coefficient; 0: a pinhole)."""
    w, h = image_size
    f = focal_from_hfov(hfov_deg, w)
    K = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]])
    R = rotation_world_from_cam(
        np.array(math.pi / 2), np.array(math.radians(pitch_deg)), np.array(math.radians(roll_deg))
    )
    settings = SynthSettings(
        steps=frames,
        fps=fps,
        real_fraction=0.0,
        min_valid_steps=1,
        child_fraction=child_fraction,
        noise=noise or NoiseModel(),
    )
    kps_all, heights = [], []
    for _ in range(50):
        if sum(len(k) for k in kps_all) >= n_people:
            break
        m = 2 * n_people
        cams = Cameras(
            K=np.repeat(K[None], m, 0),
            image_size=np.repeat(np.array([[w, h]], np.int32), m, 0),
            R_world_from_cam=np.broadcast_to(R, (m, frames, 3, 3)).copy(),
            cam_center=np.broadcast_to([0.0, 0.0, height_m], (m, frames, 3)).copy(),
            kind=np.full(m, 3),
        )
        arrays, keep = simulate(rng, m, settings, None, cameras=cams)
        keep &= arrays["valid"].sum(1) >= max(1, frames // 4)
        kps_all.append(arrays["keypoints"][keep])
        heights.append(arrays["box_size"][keep, 0])
    kps = np.concatenate(kps_all)[:n_people]
    if k1:
        centre = np.array([w / 2, h / 2])
        xy = (kps[..., :2] - centre) / f
        kps[..., :2] = centre + f * xy * (1.0 + k1 * np.sum(xy**2, axis=-1, keepdims=True))
    statures = np.concatenate(heights)[:n_people]
    out: list[tuple[float, list[Person]]] = []
    for t in range(frames):
        people = []
        for i in range(len(kps)):
            k = kps[i, t]
            found = k[:, 2] > 0
            if found.sum() < 5:
                continue
            lo, hi = k[found, :2].min(0), k[found, :2].max(0)
            people.append(Person(keypoints=k, bbox=np.r_[lo, hi], score=0.9))
        out.append((t / fps, people))
    camera = Camera(
        K=K,
        R_world_from_cam=R,
        center_world=np.array([0.0, 0.0, height_m]),
        dist=np.array([k1, 0.0, 0.0, 0.0, 0.0]) if k1 else None,
        image_size=(w, h),
        source="simulated",
    )
    return Crowd(frames=out, camera=camera, statures=statures, image_size=(w, h))
