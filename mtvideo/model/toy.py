"""A tiny synthetic dataset for tests and benchmarks: known 3D skeletons through a pinhole.

People walk (or stand) on the ground plane at 2 Hz in front of a camera mounted 1.2-2 m high,
pitched slightly down, optionally moving forward (ego motion). A fixed COCO-17 skeleton, scaled
to each person's height and turned to the walking direction, is projected with K; pixel noise is
added and a few keypoints are dropped (confidence 0). This is not the project's simulator (that
is another stage's job); it only has to be real geometry, so that learning can be measured.
"""

from __future__ import annotations

import numpy as np

from mtvideo.camera import normalized, rotation_world_from_cam, to_pixels
from mtvideo.model.data import TrajectoryData

# COCO-17 template of a 1.72 m person facing +y: (lateral x, forward y, up z) metres.
_SKELETON = np.array(
    [
        [0.00, 0.10, 1.60], [-0.03, 0.08, 1.64], [0.03, 0.08, 1.64], [-0.07, 0.0, 1.62],
        [0.07, 0.0, 1.62], [-0.19, 0.0, 1.42], [0.19, 0.0, 1.42], [-0.23, 0.02, 1.12],
        [0.23, 0.02, 1.12], [-0.25, 0.05, 0.85], [0.25, 0.05, 0.85], [-0.10, 0.0, 0.92],
        [0.10, 0.0, 0.92], [-0.11, 0.03, 0.50], [0.11, 0.03, 0.50], [-0.11, 0.0, 0.08],
        [0.11, 0.0, 0.08],
    ]
)  # fmt: skip


def _rot_z(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def camera_rotation(heading: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """R_world_from_cam for a camera looking along world heading (rad from +X), pitched down
    (:func:`mtvideo.camera.rotation_world_from_cam`, no roll)."""
    return rotation_world_from_cam(pitch, 0.0, heading)


def _toy_intrinsics(rng: np.random.Generator, n: int, W: int, H: int) -> np.ndarray:
    """(n, 3, 3) pinhole intrinsics: focal lengths of 600-1100 px, the principal point within
    about 10 px of the image centre."""
    fx = rng.uniform(600, 1100, n)
    K = np.zeros((n, 3, 3))
    K[:, 0, 0], K[:, 1, 1] = fx, fx
    K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = (
        W / 2 + rng.normal(0, 10, n),
        H / 2 + rng.normal(0, 10, n),
        1,
    )
    return K


def make_toy_dataset(
    n: int,
    seed: int = 0,
    seq_len: int = 10,
    dt: float = 0.5,
    max_distance: float = 35.0,
    noise_px: float = 1.0,
    p_drop: float = 0.05,
    ego_motion: bool = True,
) -> TrajectoryData:
    """``n`` sequences of ``seq_len`` steps; steps where the person is behind the camera or
    outside the image are marked invalid (keypoints zero)."""
    rng = np.random.default_rng(seed)
    T = seq_len
    W, H = 1280, 720
    K = _toy_intrinsics(rng, n, W, H)
    fx = K[:, 0, 0]
    cam_h = rng.uniform(1.2, 2.0, n)
    pitch = np.deg2rad(rng.uniform(0, 8, n))
    ego_speed = rng.uniform(0, 1.5, n) * (rng.random(n) < 0.5) * ego_motion
    t = np.arange(T) * dt
    # camera looks along +Y from the origin, moving forward
    C = np.zeros((n, T, 3))
    C[..., 1] = ego_speed[:, None] * t
    C[..., 2] = cam_h[:, None]
    R = np.broadcast_to(camera_rotation(np.full(n, np.pi / 2), pitch)[:, None], (n, T, 3, 3))
    # person: start in the field of view, walk with a random heading (a quarter stand still)
    dist = rng.uniform(4, max_distance, n)
    bearing = rng.uniform(-0.45, 0.45, n) * np.minimum(1.0, W / 2 / fx * 1.1)
    start = np.stack([dist * np.sin(bearing), dist * np.cos(bearing)], -1)
    speed = rng.uniform(0.8, 1.8, n) * (rng.random(n) > 0.25)
    heading = rng.uniform(-np.pi, np.pi, n)
    turn = rng.normal(0, 0.08, n)
    yaw = heading[:, None] + turn[:, None] * np.arange(T)
    step = np.stack([np.cos(yaw), np.sin(yaw)], -1) * (speed[:, None, None] * dt)
    ground = start[:, None] + np.concatenate([np.zeros((n, 1, 2)), np.cumsum(step[:, :-1], 1)], 1)
    ground = ground + C[..., :2] * 0.6  # keep people roughly ahead of a moving camera
    h = np.clip(rng.normal(1.72, 0.09, n), 1.45, 2.0)
    box = np.stack([h, rng.uniform(0.55, 0.75, n), rng.uniform(0.5, 0.9, n)], -1)
    pos = np.concatenate([ground, (h / 2)[:, None, None].repeat(T, 1)], -1)
    # skeleton points in world: turned so the body faces its heading (template faces +Y)
    body = _SKELETON[None] * (h / 1.72)[:, None, None]  # (n, 17, 3)
    rot = _rot_z(yaw - np.pi / 2)  # (n, T, 3, 3)
    pts = (
        np.einsum("ntij,nkj->ntki", rot, body)
        + np.concatenate([ground, np.zeros((n, T, 1))], -1)[:, :, None]
    )
    cam_pts = np.einsum("ntji,ntkj->ntki", R, pts - C[:, :, None])
    uv = to_pixels(*normalized(cam_pts), K[:, None, None]) + rng.normal(0, noise_px, (n, T, 17, 2))
    conf = rng.uniform(0.5, 1.0, (n, T, 17)) * (rng.random((n, T, 17)) > p_drop)
    kps = np.concatenate([uv, conf[..., None]], -1)
    # a step is valid if the person is in front of the camera and its centre is in the image
    centre = np.einsum("ntji,ntj->nti", R, pos - C)
    c_uv = to_pixels(*normalized(centre, 1e-6), K[:, None])
    valid = (
        (centre[..., 2] > 1.5)
        & (np.abs(c_uv[..., 0] - W / 2) < W / 2)
        & (np.abs(c_uv[..., 1] - H / 2) < H / 2)
    )
    kps[~valid] = 0.0
    return TrajectoryData(
        keypoints=kps,
        K=K,
        image_size=np.tile([W, H], (n, 1)),
        R_world_from_cam=R,
        cam_center=C,
        pos_world=pos,
        box_size=box,
        yaw_world=yaw,
        valid=valid,
        scene=np.array([f"toy-{seed}-{i}" for i in range(n)]),
        source=f"toy(seed={seed}, n={n})",
    )
