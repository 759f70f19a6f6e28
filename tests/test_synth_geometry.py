"""Skeleton proportions, gait and the camera model of the simulator."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mtvideo.synth.cameras import (
    HFOV_RANGE_DEG,
    RIG_KINDS,
    intrinsics,
    project,
    rotation_world_from_cam,
    sample_cameras,
)
from mtvideo.synth.gait import joint_angles
from mtvideo.synth.skeleton import (
    HEIGHT_RANGE,
    LIMBS,
    body_to_world,
    keypoints_body_frame,
    make_bodies,
    sample_heights,
)


def _project_by_hand(X, K, R, c):
    """World point (3,) -> pixel (2,) with x_cam = R^T (X - c)."""
    xc = R.T @ (np.asarray(X, float) - c)
    return np.array([K[0, 0] * xc[0] / xc[2] + K[0, 2], K[1, 1] * xc[1] / xc[2] + K[1, 2]]), xc[2]


@pytest.mark.parametrize(
    ("point", "expected_offset"),
    [
        ((10.0, 0.0, 1.5), (0.0, 0.0)),  # straight ahead: principal point
        ((10.0, -1.0, 1.5), (0.1, 0.0)),  # world -Y is to the right of a camera facing +X
        ((10.0, 0.0, 0.5), (0.0, 0.1)),  # lower in the world is lower (down = +v) in the image
        ((20.0, 2.0, 3.5), (-0.1, -0.1)),
    ],
)
def test_level_camera_projection_table(point, expected_offset):
    K = intrinsics(np.array([1280.0]), np.array([720.0]), np.array([np.deg2rad(70.0)]))
    R = rotation_world_from_cam(np.array(0.0), np.array(0.0), np.array(0.0))
    c = np.array([0.0, 0.0, 1.5])
    uv, z = project(np.asarray(point)[None, None, None], K, R[None, None], c[None, None])
    f, cx, cy = K[0, 0, 0], K[0, 0, 2], K[0, 1, 2]
    np.testing.assert_allclose(
        uv[0, 0, 0], [cx + f * expected_offset[0], cy + f * expected_offset[1]]
    )
    assert z[0, 0, 0] == pytest.approx(point[0])


def test_rotation_convention_matches_campus_calibration(example_camera):
    cal = json.loads(example_camera.read_text())
    Rc = np.asarray(cal["R_world_from_cam"])
    fwd = Rc[:, 2]
    yaw, pitch = np.arctan2(fwd[1], fwd[0]), np.arcsin(-fwd[2])
    R = rotation_world_from_cam(np.array(yaw), np.array(pitch), np.array(0.0))
    # the calibrated camera is (almost) roll-free: our yaw/pitch parametrisation reproduces it
    np.testing.assert_allclose(R, Rc, atol=0.06)
    assert np.rad2deg(pitch) == pytest.approx(16.5, abs=0.5)


def test_sampled_cameras_are_valid_rotations_and_in_range():
    rng = np.random.default_rng(3)
    cams = sample_cameras(rng, 4000, 10, 0.5)
    R = cams.R_world_from_cam.reshape(-1, 3, 3)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    hfov = np.rad2deg(2 * np.arctan(cams.image_size[:, 0] / 2 / cams.K[:, 0, 0]))
    assert hfov.min() >= HFOV_RANGE_DEG[0] - 0.5 and hfov.max() <= HFOV_RANGE_DEG[1] + 0.5
    assert len(np.unique(cams.image_size, axis=0)) >= 5
    height = cams.cam_center[..., 2]
    pitch = np.rad2deg(np.arcsin(-cams.R_world_from_cam[..., 2, 2]))
    eye = cams.kind != RIG_KINDS.index("elevated_static")
    assert height[eye].min() >= 0.95 and height[eye].max() <= 2.05
    assert np.abs(pitch[eye]).max() < 15  # level (with head wobble for walkers)
    assert height[~eye].max() <= 10.0 and pitch[~eye].max() <= 30.0 + 1e-6
    moved = np.linalg.norm(cams.cam_center[:, -1, :2] - cams.cam_center[:, 0, :2], axis=-1)
    static = np.isin(cams.kind, [RIG_KINDS.index("eye_static"), RIG_KINDS.index("elevated_static")])
    assert moved[static].max() == 0.0
    assert (moved[cams.kind == RIG_KINDS.index("eye_driving")] > 8).all()


def test_heights_and_bone_lengths_plausible():
    rng = np.random.default_rng(0)
    h = sample_heights(rng, 5000)
    assert HEIGHT_RANGE[0] <= h.min() and h.max() <= HEIGHT_RANGE[1]
    assert (h < 1.4).mean() > 0.05  # children present
    assert 1.6 < np.median(h) < 1.8
    bodies = make_bodies(h, rng)
    speed = rng.uniform(0, 2, (5000, 10))
    kp = keypoints_body_frame(bodies, joint_angles(rng, bodies, speed, 0.5))
    for name, (a, b) in LIMBS.items():
        length = np.linalg.norm(kp[:, :, a] - kp[:, :, b], axis=-1)
        # rigid bones: constant over time
        np.testing.assert_allclose(length, length[:, :1].repeat(10, 1), rtol=1e-9, err_msg=name)
        ratio = length[:, 0] / h
        assert ratio.min() > 0.12 and ratio.max() < 0.30, name
    assert kp[..., 2].min() > -1e-9  # nothing below the ground
    ankles = kp[:, :, 15:17, 2].min(-1)
    np.testing.assert_allclose(ankles, bodies.p("ankle_z")[:, None].repeat(10, 1), atol=1e-9)
    eyes = kp[:, :, 1, 2] / h[:, None]
    assert eyes.min() > 0.78 and eyes.max() < 0.97
    shoulders = np.linalg.norm(kp[:, :, 5] - kp[:, :, 6], axis=-1) / h[:, None]
    assert shoulders.min() > 0.17 and shoulders.max() < 0.26


def test_gait_swings_with_speed_and_world_placement_faces_yaw():
    rng = np.random.default_rng(1)
    bodies = make_bodies(np.full(2000, 1.75), rng)
    speed = np.concatenate([np.zeros((1000, 10)), np.full((1000, 10), 1.4)])
    kp = keypoints_body_frame(bodies, joint_angles(rng, bodies, speed, 0.5))
    stride = np.abs(kp[:, :, 15, 0] - kp[:, :, 16, 0])  # ankle separation along the walk
    assert stride[1000:].mean() > 3 * stride[:1000].mean()
    yaw = np.full((2000, 10), np.pi / 2)  # facing +Y
    world = body_to_world(kp, np.zeros((2000, 10, 2)), yaw)
    nose_ahead = world[:, :, 0, 1] - (world[:, :, 5, 1] + world[:, :, 6, 1]) / 2
    assert (nose_ahead > 0).mean() > 0.95


def test_roll_tips_the_right_side_down():
    R = rotation_world_from_cam(np.array(0.3), np.array(0.0), np.array(np.deg2rad(5.0)))
    assert R[2, 0] < 0  # the camera's x (right) axis points slightly down in the world
    np.testing.assert_allclose(np.cross(R[:, 0], R[:, 1]), R[:, 2], atol=1e-12)  # right-handed
