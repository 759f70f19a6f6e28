"""Camera poses in the self-calibrated frame: conversions between full and simple poses.

The self-calibrated world frame is the one of the simple pose of :mod:`mtvideo.camera`: centred
on the camera's foot point, Y along the optical axis projected on the ground, X to the right, Z
up, the camera at ``(0, 0, height)``. :func:`simple_pose_of` reads height, pitch and roll off any
camera; :func:`to_self_frame` maps that camera's world ground points into this frame, which is how
ground truth given in another world frame is compared with a self-calibrated estimate.
"""

from __future__ import annotations

import math

import numpy as np

from mtvideo.camera import Camera, _rotation_level, rotation_world_from_cam

#: R_world_from_cam (..., 3, 3) of simple poses from pitch and roll in radians
rotations = rotation_world_from_cam


def focal_from_hfov(hfov_deg: float, width: float) -> float:
    """Focal length in pixels of a camera ``width`` pixels wide with that horizontal FOV."""
    return (width / 2) / math.tan(math.radians(hfov_deg) / 2)


def hfov_from_focal(focal_px: float, width: float) -> float:
    """Horizontal field of view (degrees) of focal ``focal_px`` over ``width`` pixels."""
    return math.degrees(2 * math.atan((width / 2) / focal_px))


def _yaw_of(R_world_from_cam: np.ndarray) -> float:
    """Heading of the optical axis projected on the ground, as the angle that turns the self
    frame's +Y onto it (counter-clockwise about Z)."""
    fwd = R_world_from_cam[:, 2]
    return math.atan2(-fwd[0], fwd[1])


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def simple_pose_of(camera: Camera) -> tuple[float, float, float]:
    """``(height_m, pitch_deg, roll_deg)`` of a camera, as ``Camera.from_file`` reads them.

    The inverse of the simple pose: a camera built from ``height_m``, ``pitch_deg``, ``roll_deg``
    gives them back, and any full pose is reduced to them by removing its heading (yaw) and its
    position on the ground.
    """
    R = np.asarray(camera.R_world_from_cam, dtype=np.float64)
    fwd = R[:, 2]
    pitch = math.asin(float(np.clip(-fwd[2], -1.0, 1.0)))
    level = _yaw_matrix(_yaw_of(R)).T @ R  # = base @ pitch @ roll (see camera._rotation_level)
    roll_m = _rotation_level(math.degrees(pitch), 0.0).T @ level
    roll = math.atan2(roll_m[1, 0], roll_m[0, 0])
    return float(camera.center_world[2]), math.degrees(pitch), math.degrees(roll)


def to_self_frame(
    camera: Camera, xy_world: np.ndarray, axis_px: tuple[float, float] | None = None
) -> np.ndarray:
    """World ground points (..., 2) of ``camera``'s world frame → the self-calibrated frame.

    Y is along ``camera``'s optical axis, or with ``axis_px`` along its ray through that pixel:
    a self-calibrated camera takes the image centre for its principal point, so its optical axis
    is the true camera's ray through the image centre, not the true optical axis.
    """
    xy = np.asarray(xy_world, dtype=np.float64)
    R = np.asarray(camera.R_world_from_cam, dtype=np.float64)
    if axis_px is None:
        yaw = _yaw_of(R)
    else:
        ray = camera.pixel_ray_world(np.asarray([axis_px], dtype=np.float64))[0]
        yaw = math.atan2(-ray[0], ray[1])
    rot = _yaw_matrix(yaw)[:2, :2]
    return (xy - np.asarray(camera.center_world[:2], dtype=np.float64)) @ rot


def intrinsics(focal_px: float, image_size: tuple[int, int]) -> np.ndarray:
    """K with square pixels and the principal point at the image centre."""
    w, h = image_size
    return np.array([[focal_px, 0.0, w / 2], [0.0, focal_px, h / 2], [0.0, 0.0, 1.0]])


def simple_camera(
    focal_px: float,
    height_m: float,
    pitch_deg: float,
    roll_deg: float,
    image_size: tuple[int, int],
    source: str,
) -> Camera:
    """A :class:`Camera` with a simple pose, equal to what ``Camera.from_file`` makes of it."""
    return Camera(
        K=intrinsics(focal_px, image_size),
        R_world_from_cam=_rotation_level(pitch_deg, roll_deg),
        center_world=np.array([0.0, 0.0, height_m]),
        image_size=(int(image_size[0]), int(image_size[1])),
        source=source,
        pose_known=True,
    )
