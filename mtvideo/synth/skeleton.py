"""3D COCO-17 bodies: anthropometric proportions and forward kinematics.

A body is described by its standing height ``H`` and segment lengths taken as fractions of ``H``
(adult ratios after Drillis & Contini / Winter's anthropometric tables; child ratios with a larger
head and shorter legs, blended in linearly for heights below 1.5 m), each jittered per person.

Body frame: x forward, y left, z up, origin on the ground below the pelvis. Keypoints follow
:data:`mtvideo.pose.types.COCO_KEYPOINTS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.pose.types import COCO_KEYPOINTS, N_KEYPOINTS, Keypoint

# Fractions of standing height. "_z" heights above the ground, "_x" forward offsets from the neck
# axis, "_y" half-widths (left positive), limb segments as lengths.
ADULT_RATIOS: dict[str, float] = {
    "nose_z": 0.912, "eye_z": 0.936, "ear_z": 0.925,
    "nose_x": 0.058, "eye_x": 0.045, "eye_y": 0.019, "ear_y": 0.043,
    "shoulder_z": 0.818, "shoulder_y": 0.105, "upper_arm": 0.186, "forearm": 0.146,
    "hip_y": 0.062, "thigh": 0.245, "shank": 0.246, "ankle_z": 0.039,
}  # fmt: skip
CHILD_RATIOS: dict[str, float] = {
    "nose_z": 0.885, "eye_z": 0.915, "ear_z": 0.900,
    "nose_x": 0.075, "eye_x": 0.060, "eye_y": 0.026, "ear_y": 0.058,
    "shoulder_z": 0.780, "shoulder_y": 0.110, "upper_arm": 0.175, "forearm": 0.140,
    "hip_y": 0.070, "thigh": 0.225, "shank": 0.225, "ankle_z": 0.040,
}  # fmt: skip
PARAMS: tuple[str, ...] = tuple(ADULT_RATIOS)
HEIGHT_RANGE = (1.1, 2.0)

# Left/right keypoint pairs and the bones used for plausibility checks.
LR_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (k, Keypoint[k.name.replace("LEFT_", "RIGHT_")]) for k in Keypoint if k.name.startswith("LEFT_")
)
FLIP_INDEX = np.arange(N_KEYPOINTS)
for _l, _r in LR_PAIRS:
    FLIP_INDEX[_l], FLIP_INDEX[_r] = _r, _l
LEFT = np.array([COCO_KEYPOINTS[i].startswith("left") for i in range(N_KEYPOINTS)])
RIGHT = np.array([COCO_KEYPOINTS[i].startswith("right") for i in range(N_KEYPOINTS)])
_K = Keypoint
LIMBS: dict[str, tuple[int, int]] = {
    "upper_arm_l": (_K.LEFT_SHOULDER, _K.LEFT_ELBOW),
    "upper_arm_r": (_K.RIGHT_SHOULDER, _K.RIGHT_ELBOW),
    "forearm_l": (_K.LEFT_ELBOW, _K.LEFT_WRIST),
    "forearm_r": (_K.RIGHT_ELBOW, _K.RIGHT_WRIST),
    "thigh_l": (_K.LEFT_HIP, _K.LEFT_KNEE),
    "thigh_r": (_K.RIGHT_HIP, _K.RIGHT_KNEE),
    "shank_l": (_K.LEFT_KNEE, _K.LEFT_ANKLE),
    "shank_r": (_K.RIGHT_KNEE, _K.RIGHT_ANKLE),
}


@dataclass(frozen=True)
class Bodies:
    """N people: ``height`` (N,) metres and ``seg`` (N, len(PARAMS)) metres, in PARAMS order."""

    height: np.ndarray
    seg: np.ndarray

    def __post_init__(self) -> None:
        if self.height.ndim != 1 or self.seg.shape != (len(self.height), len(PARAMS)):
            raise ValueError(
                f"Bodies: height (N,), seg (N, {len(PARAMS)}); got "
                f"{self.height.shape}, {self.seg.shape}"
            )

    def __len__(self) -> int:
        return len(self.height)

    def p(self, name: str) -> np.ndarray:
        """Parameter ``name`` for all people, (N,) metres."""
        return self.seg[:, PARAMS.index(name)]


def sample_heights(rng: np.random.Generator, n: int, child_fraction: float = 0.15) -> np.ndarray:
    """Body heights (N,) in metres: women, men and children, within HEIGHT_RANGE."""
    u = rng.random(n)
    women = rng.normal(1.64, 0.07, n)
    men = rng.normal(1.77, 0.075, n)
    children = rng.uniform(HEIGHT_RANGE[0], 1.5, n)
    adult_share = (1.0 - child_fraction) / 2
    h = np.where(u < adult_share, women, np.where(u < 2 * adult_share, men, children))
    return np.clip(h, HEIGHT_RANGE[0], HEIGHT_RANGE[1])


def make_bodies(
    height: np.ndarray, rng: np.random.Generator | None = None, jitter: float = 0.03
) -> Bodies:
    """Bodies of the given heights; segment lengths jittered by ``jitter`` (relative std)."""
    height = np.asarray(height, dtype=np.float64)
    child = np.clip((1.5 - height) / 0.4, 0.0, 1.0)[:, None]
    adult = np.array([ADULT_RATIOS[k] for k in PARAMS])
    kid = np.array([CHILD_RATIOS[k] for k in PARAMS])
    ratios = (1 - child) * adult + child * kid
    if rng is not None and jitter > 0:
        # heights above the ground (the head) scale with H almost exactly; lengths vary more
        rel = np.array([0.3 if k.endswith("_z") and k != "ankle_z" else 1.0 for k in PARAMS])
        ratios = ratios * (1 + jitter * rel * rng.standard_normal(ratios.shape))
    # the standing hip height is thigh + shank + ankle_z (see keypoints_body_frame)
    seg = ratios * height[:, None]
    return Bodies(height=height, seg=seg)


@dataclass(frozen=True)
class JointAngles:
    """Joint angles in radians, each (N, T, 2) for [left, right] unless noted.

    ``hip``: thigh flexion forward from vertical; ``knee``: knee flexion (shank bends backwards);
    ``shoulder``: upper-arm flexion forward; ``elbow``: elbow flexion; ``abduction`` (N, 2): arms
    away from the body; ``lean`` (N, T): forward trunk lean; ``head_yaw`` (N, T): head turned left.
    """

    hip: np.ndarray
    knee: np.ndarray
    shoulder: np.ndarray
    elbow: np.ndarray
    abduction: np.ndarray
    lean: np.ndarray
    head_yaw: np.ndarray


def keypoints_body_frame(bodies: Bodies, ang: JointAngles) -> np.ndarray:
    """Forward kinematics: (N, T, 17, 3) keypoints in the body frame (x fwd, y left, z up)."""
    n, t = ang.lean.shape
    p = {k: bodies.p(k)[:, None] for k in PARAMS}  # (N, 1) each
    side = np.array([1.0, -1.0])  # left, right
    out = np.zeros((n, t, N_KEYPOINTS, 3))

    hip_z = p["thigh"] + p["shank"] + p["ankle_z"]  # (N, 1)
    # legs
    th, kn = ang.hip, ang.knee
    thigh, shank = p["thigh"][..., None], p["shank"][..., None]
    knee_x = thigh * np.sin(th)
    knee_z = -thigh * np.cos(th)
    ank_x = knee_x + shank * np.sin(th - kn)
    ank_z = knee_z - shank * np.cos(th - kn)
    # the lower ankle stands on the ground (ankle height above ground): vertical bob
    root = p["ankle_z"] - ank_z.min(axis=-1)  # hip joint height (N, T)
    hip_y = p["hip_y"][..., None] * side
    for j, (hi, ki, ai) in enumerate(((11, 13, 15), (12, 14, 16))):
        out[:, :, hi] = np.stack(
            [np.zeros((n, t)), np.broadcast_to(hip_y[..., j], (n, t)), root], -1
        )
        out[:, :, ki] = out[:, :, hi] + np.stack(
            [knee_x[..., j], np.zeros((n, t)), knee_z[..., j]], -1
        )
        out[:, :, ai] = out[:, :, hi] + np.stack(
            [ank_x[..., j], np.zeros((n, t)), ank_z[..., j]], -1
        )

    # upper body relative to the hip centre, leaned forward, standing heights shifted by the bob
    dz = root - hip_z  # (N, T), <= 0 when legs are apart
    lean_s, lean_c = np.sin(ang.lean), np.cos(ang.lean)

    def upper(x, y, z):  # z: standing height above ground -> leaned, bobbed point
        rel = z - hip_z
        return np.stack(
            [
                np.broadcast_to(x + rel * lean_s, (n, t)),
                np.broadcast_to(y, (n, t)),
                hip_z + dz + rel * lean_c,
            ],
            -1,
        )

    sho = [upper(0.0, s * p["shoulder_y"], p["shoulder_z"]) for s in side]
    out[:, :, 5], out[:, :, 6] = sho
    # head: offsets around the neck axis, turned by head_yaw
    neck = upper(0.0, 0.0, p["ear_z"])
    hy_c, hy_s = np.cos(ang.head_yaw), np.sin(ang.head_yaw)
    face = (
        (0, p["nose_x"], 0.0, p["nose_z"]),
        (1, p["eye_x"], p["eye_y"], p["eye_z"]),
        (2, p["eye_x"], -p["eye_y"], p["eye_z"]),
        (3, 0.0, p["ear_y"], p["ear_z"]),
        (4, 0.0, -p["ear_y"], p["ear_z"]),
    )
    for k, fx, fy, fz in face:
        fx = np.broadcast_to(fx, (n, 1))
        fy = np.broadcast_to(fy, (n, 1))
        out[:, :, k, 0] = neck[..., 0] + fx * hy_c - fy * hy_s
        out[:, :, k, 1] = neck[..., 1] + fx * hy_s + fy * hy_c
        out[:, :, k, 2] = neck[..., 2] + (fz - p["ear_z"]) * lean_c
    # arms
    ab = ang.abduction[:, None, :]  # (N, 1, 2)
    ua, fa = p["upper_arm"][..., None], p["forearm"][..., None]
    a1, a2 = ang.shoulder, ang.shoulder + ang.elbow
    cab, sab = np.cos(ab), np.sin(ab) * side
    elb = np.stack([ua * np.sin(a1) * cab, ua * sab + 0 * a1, -ua * np.cos(a1) * cab], -1)
    wri = elb + np.stack([fa * np.sin(a2) * cab, fa * sab + 0 * a2, -fa * np.cos(a2) * cab], -1)
    for j, (si, ei, wi) in enumerate(((5, 7, 9), (6, 8, 10))):
        out[:, :, ei] = out[:, :, si] + elb[:, :, j]
        out[:, :, wi] = out[:, :, si] + wri[:, :, j]
    return out


def body_to_world(kp_body: np.ndarray, ground_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Place body-frame keypoints (N, T, 17, 3) at ground points (N, T, 2) facing ``yaw`` (N, T)."""
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    x, y, z = kp_body[..., 0], kp_body[..., 1], kp_body[..., 2]
    return np.stack(
        [ground_xy[..., None, 0] + c * x - s * y, ground_xy[..., None, 1] + s * x + c * y, z], -1
    )


def box_size(bodies: Bodies, rng: np.random.Generator, moving: np.ndarray) -> np.ndarray:
    """3D box h, w, l (N, 3) metres; ``moving`` (N,) in [0, 1] widens the box along the stride."""
    h = bodies.height
    w = h * 0.36 * (1 + 0.08 * rng.standard_normal(len(h)))
    length = h * (0.30 + 0.12 * np.clip(moving, 0, 1)) * (1 + 0.10 * rng.standard_normal(len(h)))
    return np.stack([h, w, length], -1)
