"""The one camera rotation and the one ray–ground intersection that the camera, the
self-calibration, the simulator and the toy data all use."""

from __future__ import annotations

import math

import numpy as np

from mtvideo.calibration import simple_pose_of
from mtvideo.calibration.geometry import rotations, simple_camera
from mtvideo.camera import meet_plane, rotation_world_from_cam
from mtvideo.model.toy import camera_rotation
from mtvideo.synth.cameras import rotation_world_from_cam as synth_rotation


def test_rotation_is_a_proper_rotation_with_the_documented_axes():
    rng = np.random.default_rng(0)
    p, r, y = rng.uniform(-1.0, 1.0, (3, 50))
    R = rotation_world_from_cam(p, r, y)
    assert R.shape == (50, 3, 3)
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    # the optical axis (cam z) points along the heading, pitched down by ``p``
    fwd = R[..., 2]
    assert np.allclose(fwd, np.c_[np.cos(p) * np.cos(y), np.cos(p) * np.sin(y), -np.sin(p)])
    # level camera looking along +Y: cam x → world X, cam y (down) → world −Z
    level = rotation_world_from_cam(0.0)
    assert np.allclose(level, [[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    # positive roll tips the camera's right side (cam x) down
    assert rotation_world_from_cam(0.0, 0.1)[2, 0] < 0


def test_every_builder_is_the_one_rotation():
    rng = np.random.default_rng(1)
    p, r, y = rng.uniform(-1.0, 1.0, (3, 20))
    one = rotation_world_from_cam(p, r, y)
    assert np.array_equal(synth_rotation(y, p, r), one)
    assert np.array_equal(rotations(p, r), rotation_world_from_cam(p, r))
    assert np.array_equal(camera_rotation(y, p), rotation_world_from_cam(p, 0.0, y))


def test_simple_pose_round_trips_through_the_rotation():
    for pitch, roll in ((16.5, 3.0), (0.0, -5.0), (40.0, 0.0)):
        cam = simple_camera(1000.0, 6.0, pitch, roll, (1280, 720), "test")
        h, p, r = simple_pose_of(cam)
        assert (h, round(p, 9), round(r, 9)) == (6.0, pitch, roll)


def test_rays_meet_the_ground_where_the_camera_projects_it():
    cam = simple_camera(900.0, 5.0, 20.0, 2.0, (1280, 720), "test")
    ground = np.array([[1.0, 8.0, 0.0], [-4.0, 20.0, 0.0], [3.0, 12.0, 0.4]])
    uv, front = cam.project(ground)
    assert front.all()
    xy, hit = meet_plane(cam.center_world, cam.pixel_ray_world(uv), ground[:, 2])
    assert hit.all()
    assert np.allclose(xy, ground[:, :2], atol=1e-9)
    # a ray above the horizon does not meet the ground
    up = cam.R_world_from_cam @ np.array([0.0, -1.0, 0.2])
    _, hit_up = meet_plane(cam.center_world, up[None], 0.0)
    assert not hit_up[0] and math.isfinite(float(up[2]))
