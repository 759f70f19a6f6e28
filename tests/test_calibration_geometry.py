"""Pose conversions of the calibration package on the example clip's real calibration."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mtvideo.calibration import simple_pose_of, to_self_frame
from mtvideo.calibration.geometry import hfov_from_focal, simple_camera
from mtvideo.camera import Camera


@pytest.fixture(scope="module")
def truth(example_camera) -> Camera:
    return Camera.from_file(example_camera)


def test_example_camera_simple_pose(truth):
    h, p, r = simple_pose_of(truth)
    assert h == pytest.approx(7.07, abs=0.01)
    assert p == pytest.approx(16.5, abs=0.05)
    assert r == pytest.approx(3.09, abs=0.05)  # the "about 3°"
    assert hfov_from_focal(truth.K[0, 0], 768) == pytest.approx(35.9, abs=0.05)


POSES = [(5.0, 12.0, -4.0), (1.6, 0.0, 0.0), (9.0, 35.0, 6.0), (3.0, -5.0, 2.0)]


@pytest.mark.parametrize(("height", "pitch", "roll"), POSES)
def test_simple_pose_round_trips_through_the_camera_file(tmp_path, height, pitch, roll):
    path = tmp_path / "cam.json"
    data = {"K": [[800, 0, 320], [0, 800, 240], [0, 0, 1]], "height_m": height,
            "pitch_deg": pitch, "roll_deg": roll, "source": "self-calibrated (test)",
            "uncertainty": {"height_m_std": 0.1}}  # fmt: skip
    path.write_text(json.dumps(data))
    cam = Camera.from_file(path)  # extra keys are accepted
    assert simple_pose_of(cam) == pytest.approx((height, pitch, roll), abs=1e-9)
    built = simple_camera(800.0, height, pitch, roll, (640, 480), "x")
    np.testing.assert_allclose(built.R_world_from_cam, cam.R_world_from_cam, atol=1e-12)


def test_ground_truth_in_the_self_frame_projects_to_the_same_pixels(truth, shared_data):
    gt = np.loadtxt(shared_data / "clips" / "campus_walk.gt.txt", delimiter=",")
    xy = gt[:, 7:9]
    h, p, r = simple_pose_of(truth)
    selfcam = simple_camera(truth.K[0, 0], h, p, r, (768, 576), "self")
    selfcam = Camera(K=truth.K, R_world_from_cam=selfcam.R_world_from_cam,
                     center_world=selfcam.center_world, dist=truth.dist)  # fmt: skip
    a, _ = truth.project(np.c_[xy, np.zeros(len(xy))])
    b, _ = selfcam.project(np.c_[to_self_frame(truth, xy), np.zeros(len(xy))])
    np.testing.assert_allclose(a, b, atol=1e-6)
    # and the frame is camera-centred: distances on the ground are kept, the camera at the origin
    d_world = np.linalg.norm(xy - truth.center_world[:2], axis=1)
    np.testing.assert_allclose(np.linalg.norm(to_self_frame(truth, xy), axis=1), d_world)
    assert np.all(to_self_frame(truth, xy)[:, 1] > 0)  # everyone is in front of the camera
