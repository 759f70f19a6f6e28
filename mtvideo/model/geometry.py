"""Coordinate conversions, batched and differentiable (torch), plus a few NumPy helpers.

Frames:
    * pixels (u, v) with the intrinsics ``K`` (3x3, pixels);
    * the normalised input of the localizer: ``10 * K^-1 [u, v, 1]``, (x, y) of the 17 keypoints
      interleaved -> 34 numbers per frame;
    * the camera frame: metres, x right, y down, z forward;
    * spherical camera coordinates ``theta = atan2(z, x)``, ``psi = acos(y / r)``, ``r = |xyz|``;
      back: ``x = r sin(psi) cos(theta)``, ``y = r cos(psi)``,
      ``z = sqrt(max(r^2 - x^2 - y^2, 0))``;
    * the world frame: metres, Z up, ground Z = 0, reached with a per-frame rotation
      ``R_world_from_cam`` and camera centre ``C``: ``p_world = R p_cam + C``.

Every function takes arbitrary leading batch dimensions and never modifies its inputs.
"""

from __future__ import annotations

import math

import numpy as np
import torch

#: Scale of the normalised image coordinates (the released code's ``10 * K^-1 [u, v, 1]``).
NORM_SCALE = 10.0
#: Mean box size (h, w, l) and the scale used to normalise it (MonoLoco / MonoTransmotion).
BOX_MEAN = (1.72, 0.75, 0.68)
BOX_STD = 0.1


def normalize_keypoints(
    keypoints_px: torch.Tensor, K: torch.Tensor, zero_missing: bool = True
) -> torch.Tensor:
    """Keypoints (..., 17, 3) in pixels + confidence -> (..., 34) localizer input.

    ``K`` broadcasts against the leading dimensions of ``keypoints_px`` (e.g. (B, 1, 3, 3) for
    (B, T, 17, 3)). With ``zero_missing`` the (x, y) of keypoints with confidence 0 are set to 0,
    so a missing keypoint means the same whatever pixel value the detector put there.
    """
    uv = keypoints_px[..., :2]
    fx = K[..., 0, 0].unsqueeze(-1)
    fy = K[..., 1, 1].unsqueeze(-1)
    cx = K[..., 0, 2].unsqueeze(-1)
    cy = K[..., 1, 2].unsqueeze(-1)
    skew = K[..., 0, 1].unsqueeze(-1)
    y = NORM_SCALE * (uv[..., 1] - cy) / fy
    x = NORM_SCALE * (uv[..., 0] - cx - skew * (uv[..., 1] - cy) / fy) / fx
    xy = torch.stack([x, y], dim=-1)
    if zero_missing:
        xy = xy * (keypoints_px[..., 2:3] > 0).to(xy.dtype)
    return xy.flatten(-2)


def spherical_to_cam(theta: torch.Tensor, psi: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
    """(theta, psi, r) -> xyz (..., 3) in the camera frame.

    ``z`` is ``sqrt(max(r^2 - x^2 - y^2, 0))``, computed in the equivalent closed form
    ``|r sin(psi) sin(theta)|`` whose gradient is finite everywhere (the square root's is not at 0).
    This is ``z``, not ``z^2`` (the released code's directional loss used ``z^2``).
    """
    sin_psi = torch.sin(psi)
    x = r * sin_psi * torch.cos(theta)
    y = r * torch.cos(psi)
    z = torch.abs(r * sin_psi * torch.sin(theta))
    return torch.stack([x, y, z], dim=-1)


def cam_to_spherical(xyz: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """xyz (..., 3) camera frame -> (theta, psi, r)."""
    r = torch.linalg.vector_norm(xyz, dim=-1)
    theta = torch.atan2(xyz[..., 2], xyz[..., 0])
    psi = torch.acos(torch.clamp(xyz[..., 1] / r.clamp_min(1e-9), -1.0, 1.0))
    return theta, psi, r


def cam_to_world(xyz_cam: torch.Tensor, R_world_from_cam: torch.Tensor, cam_center: torch.Tensor):
    """Camera-frame points (..., 3) -> world (..., 3) with per-point rotation (..., 3, 3)."""
    return torch.einsum("...ij,...j->...i", R_world_from_cam, xyz_cam) + cam_center


def world_to_cam(xyz_world: torch.Tensor, R_world_from_cam: torch.Tensor, cam_center: torch.Tensor):
    """World points (..., 3) -> camera frame: ``R^T (p - C)``."""
    return torch.einsum("...ji,...j->...i", R_world_from_cam, xyz_world - cam_center)


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Wrap angles to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def rotation_y_from_world_yaw(yaw_world: torch.Tensor, R_world_from_cam: torch.Tensor):
    """Body heading in world XY -> KITTI ``rotation_y`` in the camera frame.

    KITTI's convention: the object's forward axis in camera coordinates is
    ``(cos ry, 0, -sin ry)``.
    """
    heading_w = torch.stack(
        [torch.cos(yaw_world), torch.sin(yaw_world), torch.zeros_like(yaw_world)], dim=-1
    )
    h = torch.einsum("...ji,...j->...i", R_world_from_cam, heading_w)
    return torch.atan2(-h[..., 2], h[..., 0])


def world_yaw_from_rotation_y(rotation_y: torch.Tensor, R_world_from_cam: torch.Tensor):
    """Inverse of :func:`rotation_y_from_world_yaw` (for a camera whose y axis is not vertical
    the heading is projected onto the ground plane)."""
    h_c = torch.stack(
        [torch.cos(rotation_y), torch.zeros_like(rotation_y), -torch.sin(rotation_y)], dim=-1
    )
    h_w = torch.einsum("...ij,...j->...i", R_world_from_cam, h_c)
    return torch.atan2(h_w[..., 1], h_w[..., 0])


def allocentric_from_rotation_y(rotation_y: torch.Tensor, xyz_cam: torch.Tensor) -> torch.Tensor:
    """KITTI ``alpha = ry - atan2(x, z)`` (the observation angle), wrapped to [-pi, pi)."""
    return wrap_angle(rotation_y - torch.atan2(xyz_cam[..., 0], xyz_cam[..., 2]))


def intrinsics_from_normalized(X: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Recover K from normalised coordinates ``X`` (34,) and pixels ``uv`` (17, 2).

    Solves ``X_x = 10 (u - cx) / fx`` and ``X_y = 10 (v - cy) / fy`` by least squares per axis
    (zero skew). Returns the 3x3 matrix (float64).
    """
    X = np.asarray(X, np.float64).reshape(17, 2)
    uv = np.asarray(uv, np.float64).reshape(17, 2)
    out = np.eye(3)
    for axis in range(2):
        A = np.stack([uv[:, axis], np.ones(17)], axis=1)
        (a, b), *_ = np.linalg.lstsq(A, X[:, axis], rcond=None)
        # X = a u + b with a = 10 / f and b = -10 c / f
        f = NORM_SCALE / a
        out[axis, axis] = f
        out[axis, 2] = -b * f / NORM_SCALE
    return out
