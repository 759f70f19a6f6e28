"""The camera model: loading (with errors that name the key), projection and the ground plane."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mtvideo.camera import Camera
from mtvideo.errors import InputError


def test_example_calibration_geometry(example_camera):
    cam = Camera.from_file(example_camera, image_size=(768, 576))
    assert cam.height_m == pytest.approx(7.0657)
    # optical axis points down by about 16.5° (data README)
    axis = cam.R_world_from_cam[:, 2]
    pitch = np.degrees(np.arcsin(-axis[2]))
    assert pitch == pytest.approx(16.5, abs=0.2)
    # pixels on the ground round-trip through projection, distortion included
    uv = np.array([[100.0, 400.0], [384.0, 500.0], [700.0, 560.0], [384.0, 300.0]])
    ground, ok = cam.ground_point(uv)
    assert ok.all()
    back, front = cam.project(np.c_[ground, np.zeros(len(uv))])
    assert front.all()
    np.testing.assert_allclose(back, uv, atol=1e-3)
    dist = np.linalg.norm(ground - cam.center_world[:2], axis=1)
    assert np.all((dist > 5) & (dist < 60))


def test_simple_pose_pitch_and_height(tmp_path):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps({"K": [[800, 0, 320], [0, 800, 240], [0, 0, 1]],
                                "height_m": 5.0, "pitch_deg": 20.0, "roll_deg": 0.0}))  # fmt: skip
    cam = Camera.from_file(path)
    # the principal point looks at the ground at h / tan(pitch) ahead, on the Y axis
    ground, ok = cam.ground_point(np.array([[320.0, 240.0]]))
    assert ok[0]
    np.testing.assert_allclose(ground[0], [0.0, 5.0 / np.tan(np.radians(20))], atol=1e-6)
    # a point to the right in the image lies at +X
    right, _ = cam.ground_point(np.array([[600.0, 300.0]]))
    assert right[0, 0] > 0


def test_default_camera_is_level():
    cam = Camera.default((768, 576), hfov_deg=60, height_m=1.6)
    assert not cam.pose_known
    assert cam.K[0, 0] == pytest.approx(384 / np.tan(np.radians(30)))
    _, ok = cam.ground_point(np.array([[384.0, 200.0]]))  # above the horizon
    assert not ok[0]
    below, ok = cam.ground_point(np.array([[384.0, 500.0]]))
    assert ok[0] and below[0, 1] > 0 and abs(below[0, 0]) < 1e-9


K = [[800, 0, 320], [0, 800, 240], [0, 0, 1]]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"height_m": 2}, "missing key 'K'"),
        ({"K": [[1, 0], [0, 1]], "height_m": 2}, "key 'K' must have shape 3x3"),
        ({"K": K}, "missing key 'R_world_from_cam'"),
        ({"K": K, "R_world_from_cam": np.eye(3).tolist()}, "missing key 'camera_center_world_m'"),
        (
            {
                "K": K,
                "R_world_from_cam": [[2, 0, 0], [0, 1, 0], [0, 0, 1]],
                "camera_center_world_m": [0, 0, 1],
            },
            "not a rotation",
        ),
        ({"K": K, "height_m": "high"}, "key 'height_m' must be a number"),
        ({"K": K, "height_m": 2, "dist": [0.1, 0.2, 0.3]}, "key 'dist'"),
        ({"K": K, "height_m": 2, "image_size": [0, 480]}, "key 'image_size'"),
        ({"K": [["a", 0, 0], [0, 1, 0], [0, 0, 1]], "height_m": 2}, "key 'K' must hold numbers"),
    ],
)
def test_bad_camera_files_name_the_key(tmp_path, content, message):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(content))
    with pytest.raises(InputError, match=message) as info:
        Camera.from_file(path)
    assert str(path) in str(info.value)


def test_an_estimated_camera_file_carries_its_spread(tmp_path, example_camera):
    """A file that ``mtvideo calibrate`` wrote has an ``uncertainty``: the tilt's, height's and
    focal length's spread reach the ground fusion; a measured calibration has none."""
    path = tmp_path / "cam.json"
    uncertainty = {"pitch_deg_std": 2.0, "height_m_std": 0.5, "focal_px_std": 80.0,
                   "pitch_deg_68": [14.0, 18.0], "n_people": 9}  # fmt: skip
    path.write_text(json.dumps({"K": K, "height_m": 5.0, "pitch_deg": 20.0, "roll_deg": 0.0,
                                "uncertainty": uncertainty}))  # fmt: skip
    cam = Camera.from_file(path)
    assert cam.extra == pytest.approx(
        {"pose_std_deg": 2.0, "height_rel_std": 0.1, "focal_rel_std": 0.1}
    )
    assert Camera.from_file(example_camera).extra == {}
    # a spread that is not known (null) counts as 0
    uncertainty.update(focal_px_std=None)
    path.write_text(
        json.dumps(
            {
                "K": K,
                "height_m": 5.0,
                "pitch_deg": 20.0,
                "roll_deg": 0.0,
                "uncertainty": uncertainty,
            }
        )
    )
    assert Camera.from_file(path).extra["focal_rel_std"] == 0.0


@pytest.mark.parametrize(
    ("uncertainty", "message"),
    [
        ("wide", "key 'uncertainty' must be a JSON object"),
        ({"pitch_deg_std": -1}, "key 'uncertainty.pitch_deg_std' must be a number >= 0"),
        ({"height_m_std": "big"}, "key 'uncertainty.height_m_std' must be a number >= 0"),
    ],
)
def test_bad_uncertainty_names_the_key(tmp_path, uncertainty, message):
    path = tmp_path / "cam.json"
    path.write_text(
        json.dumps(
            {
                "K": K,
                "height_m": 5.0,
                "pitch_deg": 20.0,
                "roll_deg": 0.0,
                "uncertainty": uncertainty,
            }
        )
    )
    with pytest.raises(InputError, match=message):
        Camera.from_file(path)


def test_camera_file_not_json_or_missing(tmp_path):
    bad = tmp_path / "cam.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        Camera.from_file(bad)
    with pytest.raises(InputError, match="not found"):
        Camera.from_file(tmp_path / "none.json")


def test_image_size_mismatch(example_camera):
    with pytest.raises(InputError, match="image_size"):
        Camera.from_file(example_camera, image_size=(640, 480))


def test_one_ray_plane_intersection_serves_one_camera_and_a_camera_per_row(example_camera):
    """``pixel_rays``/``meet_plane`` with per-row cameras (the benchmarks' tables) give what each
    camera's own ``ground_point`` gives, at the ground and at a raised plane."""
    from mtvideo.camera import meet_plane, pixel_rays

    cam = Camera.from_file(example_camera, image_size=(768, 576))
    level = Camera.default((768, 576), hfov_deg=60, height_m=1.6)
    uv = np.array([[100.0, 400.0], [384.0, 500.0]])
    und = np.vstack([cam.undistort_pixels(uv[:1]), level.undistort_pixels(uv[1:])])
    K = np.stack([cam.K, level.K])
    R = np.stack([cam.R_world_from_cam, level.R_world_from_cam])
    C = np.stack([cam.center_world, level.center_world])
    for z in (0.0, 0.1):
        xy, ok = meet_plane(C, pixel_rays(K, R, und), z)
        assert ok.all()
        np.testing.assert_allclose(xy[0], cam.ground_point(uv[:1], z)[0][0], atol=1e-9)
        np.testing.assert_allclose(xy[1], level.ground_point(uv[1:], z)[0][0], atol=1e-9)
        # the hit lies on the plane: projecting it back gives the pixel
        back, _ = cam.project(np.c_[xy[:1], [z]])
        np.testing.assert_allclose(back[0], uv[0], atol=1e-3)
    # a plane above the camera is never met
    _, ok = level.ground_point(uv[1:], z=2.0)
    assert not ok.any()


def _project_5_coefficients(cam: Camera, xyz_world: np.ndarray) -> np.ndarray:
    """The former hand-coded projection (k1, k2, p1, p2, k3 only), the reference it replaces."""
    cam_pts = cam.world_to_cam(xyz_world)
    xn, yn = cam_pts[:, 0] / cam_pts[:, 2], cam_pts[:, 1] / cam_pts[:, 2]
    k1, k2, p1, p2, k3 = cam.dist[:5]
    r2 = xn**2 + yn**2
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn**2)
    yd = yn * radial + p1 * (r2 + 2 * yn**2) + 2 * p2 * xn * yn
    return np.c_[cam.K[0, 0] * xd + cam.K[0, 2], cam.K[1, 1] * yd + cam.K[1, 2]]


def test_projection_matches_the_5_coefficient_model_on_the_example(example_camera):
    cam = Camera.from_file(example_camera, image_size=(768, 576))
    uv = np.stack(np.meshgrid(np.linspace(0, 767, 9), np.linspace(300, 575, 6)), -1).reshape(-1, 2)
    ground, ok = cam.ground_point(uv)
    assert ok.all()
    pts = np.c_[ground, np.zeros(len(ground))]
    uv_cv, front = cam.project(pts)
    assert front.all()
    np.testing.assert_allclose(uv_cv, _project_5_coefficients(cam, pts), atol=1e-9)


@pytest.mark.parametrize("n_coeffs", [8, 14])
def test_projection_applies_every_coefficient_undistortion_inverts(example_camera, n_coeffs):
    """With a rational (8) or full (14) model, project → undistort is the identity; the former
    5-coefficient projection was pixels off here."""
    base = Camera.from_file(example_camera, image_size=(768, 576))
    dist = np.zeros(n_coeffs)
    dist[:8] = [-0.157193, 0.064655, 0.0004, -0.0003, 0.01, 0.05, -0.02, 0.01]
    if n_coeffs == 14:
        dist[8:] = [0.001, -0.0005, 0.0008, 0.0002, 0.002, -0.001]
    cam = Camera(
        K=base.K, R_world_from_cam=base.R_world_from_cam, center_world=base.center_world, dist=dist
    )
    und = np.stack(np.meshgrid(np.linspace(20, 747, 7), np.linspace(320, 560, 5)), -1)
    xy, ok = cam.meet_plane(cam.rays_world(und.reshape(-1, 2)))
    assert ok.all()
    pts = np.c_[xy, np.zeros(len(xy))]
    distorted, _ = cam.project(pts)
    np.testing.assert_allclose(cam.undistort_pixels(distorted), und.reshape(-1, 2), atol=1e-3)
    np.testing.assert_allclose(cam.project(pts, distort=False)[0], und.reshape(-1, 2), atol=1e-5)
    assert np.abs(distorted - _project_5_coefficients(cam, pts)).max() > 0.5
