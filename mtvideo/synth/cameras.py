"""Pinhole cameras: intrinsics, mounting poses, ego-motion, projection.

Camera frame x right, y down, z forward; world frame metres, Z up, ground Z = 0.
``R_world_from_cam`` has the camera axes (right, down, forward) as its columns, so a world point
``X`` has camera coordinates ``R.T @ (X - c)``. There is no lens distortion (pinhole).

Rigs (:data:`RIG_KINDS`): eye level (1.0–2.0 m, level) static, carried by a walker (head-mounted
or robot: head bob, pitch/roll wobble, looking around), or on a car (2–10 m/s, gentle turns); and
elevated static views (2–10 m high, pitched down 3–30°, aimed at a point 8–30 m away).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.camera import normalized, to_pixels
from mtvideo.camera import rotation_world_from_cam as camera_rotation

RESOLUTIONS: tuple[tuple[int, int], ...] = (
    (640, 480), (768, 576), (1024, 576), (1280, 720), (1242, 375),
    (1600, 900), (1920, 1080), (1280, 960), (1440, 1080),
)  # fmt: skip
HFOV_RANGE_DEG = (40.0, 100.0)
RIG_KINDS: tuple[str, ...] = ("eye_static", "eye_walking", "eye_driving", "elevated_static")
RIG_PROBS = (0.25, 0.25, 0.2, 0.3)


@dataclass(frozen=True)
class Cameras:
    """Per-sequence cameras: K (N, 3, 3), image_size (N, 2) w, h, R_world_from_cam (N, T, 3, 3),
    cam_center (N, T, 3), kind (N,) index into RIG_KINDS."""

    K: np.ndarray
    image_size: np.ndarray
    R_world_from_cam: np.ndarray
    cam_center: np.ndarray
    kind: np.ndarray


def rotation_world_from_cam(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """R (..., 3, 3) for optical-axis heading ``yaw`` (from +X toward +Y), ``pitch`` (down
    positive) and ``roll`` (about the optical axis; positive tips the camera's right side down):
    :func:`mtvideo.camera.rotation_world_from_cam`."""
    return camera_rotation(pitch, roll, yaw)


def intrinsics(
    width: np.ndarray, height: np.ndarray, hfov: np.ndarray, rng: np.random.Generator | None = None
) -> np.ndarray:
    """K (N, 3, 3) from image size and horizontal FOV (rad); principal point jittered by ~1 %."""
    n = len(width)
    fx = width / (2 * np.tan(hfov / 2))
    fy = fx.copy()
    cx, cy = width / 2.0, height / 2.0
    if rng is not None:
        fy = fx * (1 + rng.normal(0, 0.003, n))
        cx = cx + rng.normal(0, 0.01, n) * width
        cy = cy + rng.normal(0, 0.01, n) * height
    K = np.zeros((n, 3, 3))
    K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = fx, fy, cx, cy, 1.0
    return K


def sample_cameras(rng: np.random.Generator, n: int, steps: int, dt: float) -> Cameras:
    """Random rigs for ``n`` sequences of ``steps`` frames ``dt`` s apart, starting near the
    world origin with a random heading."""
    res = np.array(RESOLUTIONS)[rng.integers(0, len(RESOLUTIONS), n)]
    w, h = res[:, 0].astype(float), res[:, 1].astype(float)
    hfov = np.deg2rad(rng.uniform(*HFOV_RANGE_DEG, n))
    K = intrinsics(w, h, hfov, rng)
    kind = rng.choice(len(RIG_KINDS), size=n, p=RIG_PROBS)
    tt = np.arange(steps)[None, :] * dt
    heading0 = rng.uniform(-np.pi, np.pi, (n, 1))

    # eye level
    height = np.repeat(rng.uniform(1.0, 2.0, (n, 1)), steps, 1)
    pitch = np.repeat(rng.normal(0.0, np.deg2rad(1.5), (n, 1)), steps, 1)
    roll = np.repeat(rng.normal(0.0, np.deg2rad(1.0), (n, 1)), steps, 1)
    # ego motion: speed and yaw rate per sequence, walking or driving
    walk = kind == 1
    drive = kind == 2
    speed = np.where(walk, rng.uniform(0.6, 1.6, n), np.where(drive, rng.uniform(2, 10, n), 0.0))
    yaw_rate = np.where(
        walk, rng.normal(0, np.deg2rad(8), n), np.where(drive, rng.normal(0, np.deg2rad(6), n), 0.0)
    )
    body_yaw = heading0 + yaw_rate[:, None] * tt
    look = np.where(walk[:, None], np.cumsum(rng.normal(0, np.deg2rad(4), (n, steps)), 1), 0.0)
    step_dir = np.stack([np.cos(body_yaw), np.sin(body_yaw)], -1)
    disp = np.concatenate(
        [np.zeros((n, 1, 2)), np.cumsum(speed[:, None, None] * dt * step_dir[:, :-1], 1)], 1
    )
    wob = walk[:, None]
    height = height + wob * 0.02 * np.sin(rng.uniform(0, 2 * np.pi, (n, 1)) + 2 * np.pi * 1.8 * tt)
    pitch = pitch + wob * rng.normal(0, np.deg2rad(2.5), (n, steps))
    roll = roll + wob * rng.normal(0, np.deg2rad(1.5), (n, steps))
    yaw = body_yaw + look

    # elevated static: aim at a ground point 8–30 m away, pitch within 3–30°
    elev = kind == 3
    e_h = rng.uniform(2.0, 10.0, n)
    aim = rng.uniform(8.0, 30.0, n)
    e_pitch = np.clip(
        np.arctan2(e_h, aim) + rng.normal(0, np.deg2rad(3), n), np.deg2rad(3), np.deg2rad(30)
    )
    height = np.where(elev[:, None], e_h[:, None], height)
    pitch = np.where(elev[:, None], e_pitch[:, None], pitch)

    R = rotation_world_from_cam(yaw, pitch, roll)
    center = np.concatenate([disp, height[..., None]], -1)
    return Cameras(
        K=K, image_size=res.astype(np.int32), R_world_from_cam=R, cam_center=center, kind=kind
    )


def world_to_cam(points: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Camera coordinates (N, T, P, 3) of world points (N, T, P, 3); R (N, T, 3, 3), c (N, T, 3)."""
    return np.einsum("ntji,ntpj->ntpi", R, points - c[:, :, None, :])


def project(
    points: np.ndarray, K: np.ndarray, R: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, T, P, 2) and depth z (N, T, P) of world points; K (N, 3, 3)."""
    pc = world_to_cam(points, R, c)
    xn, yn = normalized(pc, 1e-6, two_sided=True)  # behind the camera: the mirrored image
    return to_pixels(xn, yn, K[:, None, None]), pc[..., 2]
