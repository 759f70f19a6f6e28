"""Coordinate conversions: round trips and hand-checked values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from mtvideo.model import geometry as g
from mtvideo.model.toy import camera_rotation


def _rand_cam_points(n=200, seed=0):
    rng = np.random.default_rng(seed)
    xyz = np.stack([rng.uniform(-10, 10, n), rng.uniform(-3, 3, n), rng.uniform(1, 50, n)], -1)
    return torch.tensor(xyz, dtype=torch.float64)


def test_spherical_round_trip():
    xyz = _rand_cam_points()
    theta, psi, r = g.cam_to_spherical(xyz)
    assert torch.allclose(g.spherical_to_cam(theta, psi, r), xyz, atol=1e-9)
    # the definitions of the issue: theta = atan2(z, x), psi = acos(y / r)
    assert torch.allclose(theta, torch.atan2(xyz[:, 2], xyz[:, 0]))
    assert torch.allclose(psi, torch.acos(xyz[:, 1] / xyz.norm(dim=1)))


@pytest.mark.parametrize(
    ("theta", "psi", "r", "expected"),
    [
        (math.pi / 2, math.pi / 2, 10.0, (0.0, 0.0, 10.0)),  # straight ahead
        (0.0, math.pi / 2, 5.0, (5.0, 0.0, 0.0)),  # to the right
        (math.pi / 2, math.pi / 3, 2.0, (0.0, 1.0, math.sqrt(3))),  # ahead and below
    ],
)
def test_spherical_to_cam_table(theta, psi, r, expected):
    out = g.spherical_to_cam(torch.tensor(theta), torch.tensor(psi), torch.tensor(r))
    assert out.tolist() == pytest.approx(expected, abs=1e-6)


def test_z_is_sqrt_form_not_square():
    theta, psi, r = torch.tensor(1.2), torch.tensor(1.4), torch.tensor(7.0)
    xyz = g.spherical_to_cam(theta, psi, r)
    z_sqrt = torch.sqrt(torch.clamp(r**2 - xyz[0] ** 2 - xyz[1] ** 2, min=0))
    assert float(xyz[2]) == pytest.approx(float(z_sqrt), rel=1e-5)
    assert float(xyz[2]) != pytest.approx(float(z_sqrt**2), rel=1e-2)


def test_spherical_gradient_finite_at_zero_depth():
    theta = torch.tensor(0.0, requires_grad=True)
    xyz = g.spherical_to_cam(theta, torch.tensor(1.0), torch.tensor(3.0))
    xyz.sum().backward()
    assert torch.isfinite(theta.grad)


def test_cam_world_round_trip():
    R = torch.tensor(camera_rotation(np.array([0.3, 2.0]), np.array([0.1, 0.2])))
    C = torch.tensor([[1.0, 2.0, 1.5], [-3.0, 0.5, 2.0]], dtype=torch.float64)
    p = _rand_cam_points(2)
    w = g.cam_to_world(p, R, C)
    assert torch.allclose(g.world_to_cam(w, R, C), p, atol=1e-9)
    # a rotation: distances from the camera are kept
    assert torch.allclose((w - C).norm(dim=-1), p.norm(dim=-1))


def test_camera_rotation_axes():
    R = camera_rotation(np.array([np.pi / 2]), np.array([0.0]))[0]
    assert R @ np.array([0, 0, 1.0]) == pytest.approx([0, 1, 0])  # forward -> +Y
    assert R @ np.array([0, 1.0, 0]) == pytest.approx([0, 0, -1])  # down -> -Z
    Rp = camera_rotation(np.array([np.pi / 2]), np.array([0.2]))[0]
    assert (Rp @ np.array([0, 0, 1.0]))[2] < 0  # pitched down: forward points below horizon


def test_normalize_keypoints_matches_inverse_K():
    K = torch.tensor([[700.0, 0, 600], [0, 710.0, 180], [0, 0, 1]])
    rng = np.random.default_rng(1)
    kps = torch.tensor(
        np.concatenate([rng.uniform(0, 1200, (2, 17, 2)), np.ones((2, 17, 1))], -1),
        dtype=torch.float32,
    )
    kps[1, 3, 2] = 0.0  # a missing keypoint
    out = g.normalize_keypoints(kps, K, zero_missing=True)
    uv1 = torch.cat([kps[..., :2], torch.ones(2, 17, 1)], -1)
    ref = 10 * uv1 @ torch.linalg.inv(K).T
    assert out.shape == (2, 34)
    assert torch.allclose(out[0], ref[0, :, :2].reshape(-1), atol=1e-5)
    assert out[1, 6:8].tolist() == [0.0, 0.0]
    raw = g.normalize_keypoints(kps, K, zero_missing=False)
    assert torch.allclose(raw[1, 6:8], ref[1, 3, :2], atol=1e-5)


def test_intrinsics_recovered_by_least_squares():
    K = np.array([[721.5377, 0, 609.5593], [0, 721.5377, 172.854], [0, 0, 1]])
    uv = np.random.default_rng(2).uniform(0, 1000, (17, 2))
    X = (10 * (np.c_[uv, np.ones(17)] @ np.linalg.inv(K).T))[:, :2].reshape(-1)
    assert g.intrinsics_from_normalized(X, uv) == pytest.approx(K, rel=1e-9)


def test_yaw_round_trip_and_alpha():
    R = torch.tensor(camera_rotation(np.array([0.7]), np.array([0.0])))[0]
    yaw = torch.linspace(-3.0, 3.0, 13, dtype=torch.float64)
    ry = g.rotation_y_from_world_yaw(yaw, R.expand(13, 3, 3))
    back = g.world_yaw_from_rotation_y(ry, R.expand(13, 3, 3))
    assert torch.allclose(g.wrap_angle(back - yaw), torch.zeros(13, dtype=torch.float64), atol=1e-9)
    # straight ahead, alpha equals rotation_y
    alpha = g.allocentric_from_rotation_y(ry, torch.tensor([0.0, 0.0, 10.0], dtype=torch.float64))
    assert torch.allclose(g.wrap_angle(alpha - ry), torch.zeros(13, dtype=torch.float64), atol=1e-9)
