"""The camera model: intrinsics, distortion and the pose that ties pixels to a metric ground plane.

Conventions (shared with the model and the simulator):

* camera frame: metres, x right, y down, z forward;
* world frame: metres, Z up, the ground is Z = 0; ``p_world = R_world_from_cam @ p_cam + C``.

A camera file is JSON with ``K`` (3×3, pixels), optional ``dist`` (OpenCV's 4, 5, 8, 12 or 14
coefficients ``[k1, k2, p1, p2[, k3[, k4, k5, k6[, s1, s2, s3, s4[, τx, τy]]]]]``),
optional ``image_size`` ``[width, height]``, and either a full pose (``R_world_from_cam`` 3×3 and
``camera_center_world_m`` ``[X, Y, Z]``) or a simple one (``height_m``, ``pitch_deg`` down-positive,
``roll_deg``). With the simple pose, and for the default camera used when no file is given, the
world frame is camera-centred: X to the right, Y forward (along the optical axis projected on the
ground), the camera at ``(0, 0, height_m)``. The keys' shapes and ranges are declared once, in
the file's schema (:class:`mtvideo.camera_file.CameraFile`); other keys are ignored.

Every projection of the package goes through :func:`normalized`, an optional distortion
(:func:`radial_distort`, :func:`opencv_distort`) and :func:`to_pixels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError

#: Horizontal field of view assumed without a camera file: a typical phone or action camera in
#: its default (non-wide) mode.
DEFAULT_HFOV_DEG = 60.0
#: Height assumed without a camera file: a hand-held or head-mounted camera at eye level.
DEFAULT_HEIGHT_M = 1.6


#: the :attr:`Camera.extra` keys of an estimated camera's spread (see :func:`estimate_spread`)
SPREAD_KEYS = ("pose_std_deg", "height_rel_std", "focal_rel_std")


def estimate_spread(
    pitch_std_deg: float | None,
    height_m: float,
    height_std_m: float | None,
    focal_px: float,
    focal_std_px: float | None,
) -> dict[str, float]:
    """How uncertain an estimated camera is, as the :attr:`Camera.extra` keys the trajectory
    stage reads: the tilt's standard deviation (``pose_std_deg``) and the height's relative one
    (``height_rel_std``) widen the feet's ground positions; the focal length's relative one
    (``focal_rel_std``) widens the network's, whose distances are proportional to it. Unknown
    spreads count as 0, as for a measured calibration."""

    def relative(std: float | None, value: float) -> float:
        return float(std / value) if std and value > 0 else 0.0

    return {
        "pose_std_deg": float(pitch_std_deg or 0.0),
        "height_rel_std": relative(height_std_m, height_m),
        "focal_rel_std": relative(focal_std_px, focal_px),
    }


def check_assumed_camera(hfov_deg: float, height_m: float) -> None:
    """Refuse ``--hfov``/``--height`` values no camera has, as camera files refuse them (the
    height is metres above the ground, so <= 0 would put the camera in or under it)."""
    if not 1.0 < hfov_deg < 179.0:
        raise InputError(f"--hfov must be between 1 and 179 degrees, got {hfov_deg}")
    if not (math.isfinite(height_m) and height_m > 0):
        raise InputError(f"--height must be > 0 (metres above the ground), got {height_m}")


def rotation_world_from_cam(
    pitch_rad: np.ndarray | float,
    roll_rad: np.ndarray | float = 0.0,
    yaw_rad: np.ndarray | float = math.pi / 2,
) -> np.ndarray:
    """R_world_from_cam (..., 3, 3), vectorised: the project's one camera rotation.

    A level camera looking along world +Y maps cam x → world X, cam z → world Y, cam y (down) →
    world −Z. ``pitch_rad`` (down positive) turns about the camera x axis, ``roll_rad`` about the
    optical axis (positive tips the camera's right side down), and ``yaw_rad`` is the heading of
    the optical axis from world +X towards +Y (π/2: the simple pose's +Y).
    """
    p, r, y = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (pitch_rad, roll_rad, yaw_rad))
    )
    cp, sp, cr, sr = np.cos(p), np.sin(p), np.cos(r), np.sin(r)
    # base @ pitch @ roll multiplied out, then turned about Z by yaw − π/2
    level = np.empty((*p.shape, 3, 3))
    level[..., 0, 0], level[..., 0, 1], level[..., 0, 2] = cr, -sr, 0.0
    level[..., 1, 0], level[..., 1, 1], level[..., 1, 2] = -sp * sr, -sp * cr, cp
    level[..., 2, 0], level[..., 2, 1], level[..., 2, 2] = -cp * sr, -cp * cr, -sp
    if np.all(y == math.pi / 2):  # the simple pose: no turn (and no rounding from one)
        return level
    cz, sz = np.sin(y), -np.cos(y)  # cos and sin of yaw − π/2
    out = level.copy()
    out[..., 0, :] = cz[..., None] * level[..., 0, :] - sz[..., None] * level[..., 1, :]
    out[..., 1, :] = sz[..., None] * level[..., 0, :] + cz[..., None] * level[..., 1, :]
    return out


def _rotation_level(pitch_deg: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    """The simple pose's rotation from degrees (:func:`rotation_world_from_cam`)."""
    return rotation_world_from_cam(math.radians(pitch_deg), math.radians(roll_deg))


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated (or assumed) pinhole camera with an optional OpenCV distortion.

    Attributes:
        K: (3, 3) intrinsics in pixels.
        R_world_from_cam: (3, 3) rotation, camera → world.
        center_world: (3,) camera centre in world metres.
        dist: OpenCV distortion (4, 5, 8, 12 or 14 coefficients) or None.
        image_size: (width, height) or None.
        source: where the camera came from (a path, or "default (...)"), for provenance.
        pose_known: False when the pose is an assumption (default camera).
    """

    K: np.ndarray
    R_world_from_cam: np.ndarray
    center_world: np.ndarray
    dist: np.ndarray | None = None
    image_size: tuple[int, int] | None = None
    source: str = "default"
    pose_known: bool = True
    extra: dict = field(default_factory=dict)

    @classmethod
    def default(
        cls,
        image_size: tuple[int, int],
        hfov_deg: float = DEFAULT_HFOV_DEG,
        height_m: float = DEFAULT_HEIGHT_M,
    ) -> Camera:
        """A level camera at ``height_m`` with square pixels and the given horizontal FOV."""
        check_assumed_camera(hfov_deg, height_m)
        w, h = image_size
        f = (w / 2) / math.tan(math.radians(hfov_deg) / 2)
        K = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]], dtype=np.float64)
        return cls(
            K=K,
            R_world_from_cam=_rotation_level(),
            center_world=np.array([0.0, 0.0, height_m]),
            image_size=(int(w), int(h)),
            source=f"default (level, hfov {hfov_deg:g}°, height {height_m:g} m)",
            pose_known=False,
        )

    @classmethod
    def from_file(cls, path: str | Path, image_size: tuple[int, int] | None = None) -> Camera:
        """Load a camera JSON file, checked against its schema
        (:class:`mtvideo.camera_file.CameraFile`); every problem is an :class:`InputError`
        naming the file and the key."""
        from mtvideo.camera_file import read_camera_file  # pydantic: only for camera files

        path = Path(path)
        data = read_camera_file(path)
        size = None if data.image_size is None else (data.image_size[0], data.image_size[1])
        if size is not None and image_size is not None and tuple(image_size) != size:
            raise InputError(
                f"key 'image_size' is {size[0]}x{size[1]} but the video is "
                f"{image_size[0]}x{image_size[1]}",
                path,
            )
        K = np.asarray(data.K, dtype=np.float64)
        if data.R_world_from_cam is not None and data.camera_center_world_m is not None:
            R = np.asarray(data.R_world_from_cam, dtype=np.float64)
            C = np.asarray(data.camera_center_world_m, dtype=np.float64)
        else:  # the schema makes sure a simple pose is complete
            R = _rotation_level(float(data.pitch_deg or 0.0), float(data.roll_deg or 0.0))
            C = np.array([0.0, 0.0, float(data.height_m or 0.0)])
        spread: dict[str, float] = {}
        if data.uncertainty is not None:  # written by ``mtvideo calibrate``: place people as
            # the self-calibration inside ``process`` does; a measured calibration has none
            u = data.uncertainty
            focal = 0.5 * float(K[0, 0] + K[1, 1])
            spread = estimate_spread(
                u.pitch_deg_std, float(C[2]), u.height_m_std, focal, u.focal_px_std
            )
        return cls(
            K=K,
            R_world_from_cam=R,
            center_world=C,
            dist=None if data.dist is None else np.asarray(data.dist, dtype=np.float64),
            image_size=size,
            source=str(path),
            pose_known=True,
            extra=spread,
        )

    # -- geometry ---------------------------------------------------------------------------

    @property
    def height_m(self) -> float:
        return float(self.center_world[2])

    def undistort_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Map distorted pixel coordinates (..., 2) to ideal pinhole pixels with the same K."""
        if self.dist is None or not np.any(self.dist):
            return np.asarray(uv, dtype=np.float64)
        import cv2

        pts = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        out = cv2.undistortPoints(pts, self.K, self.dist, P=self.K)
        return out.reshape(np.shape(uv))

    def cam_to_world(self, xyz_cam: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points → world points."""
        return np.asarray(xyz_cam) @ self.R_world_from_cam.T + self.center_world

    def world_to_cam(self, xyz_world: np.ndarray) -> np.ndarray:
        return (np.asarray(xyz_world) - self.center_world) @ self.R_world_from_cam

    def project(self, xyz_world: np.ndarray, distort: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """World points (..., 3) → pixels (..., 2) and a mask of points in front of the camera."""
        cam = self.world_to_cam(xyz_world)
        front = cam[..., 2] > MIN_FRONT_DEPTH_M
        xn, yn = normalized(cam, MIN_FRONT_DEPTH_M)
        if distort and self.dist is not None and np.any(self.dist):
            xn, yn = opencv_distort(xn, yn, self.dist)
        return to_pixels(xn, yn, self.K), front

    def rays_world(self, uv_undistorted: np.ndarray) -> np.ndarray:
        """Unit world rays (..., 3) through pixels (..., 2) that are already undistorted."""
        return pixel_rays(self.K, self.R_world_from_cam, uv_undistorted)

    def meet_plane(self, rays: np.ndarray, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Where world rays (..., 3) from the camera centre meet Z = ``z``: XY, mask of hits."""
        return meet_plane(self.center_world, rays, z)

    def pixel_ray_world(self, uv: np.ndarray) -> np.ndarray:
        """Unit ray directions (..., 3) in the world frame through (distorted) image pixels."""
        return self.rays_world(self.undistort_pixels(uv))

    def ground_point(self, uv: np.ndarray, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Intersect image pixels' rays with the plane Z = ``z`` (the ground by default): world
        XY (..., 2), mask of valid hits."""
        return self.meet_plane(self.pixel_ray_world(uv), z)

    def describe(self) -> dict:
        """JSON-friendly description for the outputs' metadata."""
        return {
            "source": self.source,
            "pose_known": self.pose_known,
            "K": self.K.tolist(),
            "dist": None if self.dist is None else self.dist.tolist(),
            "image_size": None if self.image_size is None else list(self.image_size),
            "R_world_from_cam": self.R_world_from_cam.tolist(),
            "camera_center_world_m": self.center_world.tolist(),
        }


#: the camera-frame depth (metres) a point needs to count as in front of the camera
#: (:meth:`Camera.project`)
MIN_FRONT_DEPTH_M = 1e-3


# -- the pinhole projection, in three steps that every projection of the package goes through:
# camera-frame points → normalized coordinates → (optionally) distorted → pixels through K


def normalized(
    cam: np.ndarray, min_depth: float | None = None, two_sided: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Normalized image coordinates ``x/z, y/z`` of camera-frame points (..., 3).

    With ``min_depth`` a depth below it counts as ``min_depth``: points at or behind the camera
    get finite coordinates that mean nothing (callers mask them by depth), and a clamped depth has
    no derivative (the self-calibration's Jacobian relies on it). ``two_sided`` replaces only
    depths within ``min_depth`` of zero, so that points behind the camera keep the mirrored
    coordinates of the pinhole equations (the simulator's occlusion bands and pose centres use
    them). Without ``min_depth`` the depth is used as it is.
    """
    cam = np.asarray(cam)
    z = cam[..., 2]
    if min_depth is not None:
        z = np.where(np.abs(z) < min_depth, min_depth, z) if two_sided else np.maximum(z, min_depth)
    return cam[..., 0] / z, cam[..., 1] / z


def radial_distort(xn: np.ndarray, yn: np.ndarray, k1: float) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's first radial coefficient alone, ``(1 + k1 r²)``, in NumPy: the lens the
    self-calibration fits inside its least-squares loop, where a call into OpenCV would cost more
    than the rest of the projection."""
    gain = 1.0 + k1 * (xn**2 + yn**2)
    return xn * gain, yn * gain


def to_pixels(xn: np.ndarray, yn: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (..., 2) of normalized coordinates (...) through intrinsics ``K`` (..., 3, 3).

    K's leading axes broadcast against the points' from the right, so a batch of cameras
    (N, 3, 3) for points (N, T, P) is passed as ``K[:, None, None]``. The skew ``K[0, 1]`` is
    applied; ``K[1, 0]`` is zero in every intrinsics matrix.
    """
    K = np.asarray(K)
    u = K[..., 0, 0] * xn + K[..., 0, 1] * yn + K[..., 0, 2]
    v = K[..., 1, 1] * yn + K[..., 1, 2]
    return np.stack([u, v], axis=-1)


def opencv_distort(
    xn: np.ndarray, yn: np.ndarray, dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Apply OpenCV's distortion model to normalized image coordinates, through
    ``cv2.projectPoints`` so that every coefficient count ``cv2.undistortPoints`` inverts is
    applied (the skew of K is then applied by the caller, as for undistorted points)."""
    import cv2

    shape = np.shape(xn)
    pts = np.stack([np.ravel(xn), np.ravel(yn), np.ones(np.size(xn))], axis=-1)
    if not len(pts):
        return np.asarray(xn, dtype=np.float64), np.asarray(yn, dtype=np.float64)
    zero = np.zeros(3)
    out, _ = cv2.projectPoints(
        pts.reshape(-1, 1, 3), zero, zero, np.eye(3), np.asarray(dist, dtype=np.float64)
    )
    out = out.reshape(-1, 2)
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape)


#: a ray must descend at least this much (the Z of a unit direction) to meet a plane below the
#: camera: a flatter one meets it beyond 10⁴ camera heights, where no position means anything
MIN_RAY_DESCENT = 1e-4


def pixel_rays(
    K: np.ndarray, R_world_from_cam: np.ndarray, uv_undistorted: np.ndarray
) -> np.ndarray:
    """Unit world rays (..., 3) through undistorted pixels (..., 2).

    ``K`` and ``R_world_from_cam`` are one camera's (3, 3) or one per pixel (..., 3, 3), for
    tables that mix cameras.
    """
    uv = np.asarray(uv_undistorted, dtype=np.float64)
    pix = np.concatenate([uv, np.ones((*uv.shape[:-1], 1))], axis=-1)
    K_inv = np.linalg.inv(K)
    R = np.asarray(R_world_from_cam, dtype=np.float64)
    if K_inv.ndim == 2 and R.ndim == 2:
        rays = pix @ K_inv.T @ R.T
    else:
        rays = np.einsum("...ij,...j->...i", R, np.einsum("...ij,...j->...i", K_inv, pix))
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def meet_plane(
    center_world: np.ndarray, rays: np.ndarray, z: float | np.ndarray = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Where rays (..., 3) from ``center_world`` ((3,) or (..., 3)) meet the plane Z = ``z``
    (one height, or one per ray): the project's one ray–ground intersection.

    Returns XY (..., 2), NaN where there is no hit, and the mask of hits: rays that descend by at
    least :data:`MIN_RAY_DESCENT` from a centre above the plane.
    """
    center = np.asarray(center_world, dtype=np.float64)
    rays = np.asarray(rays, dtype=np.float64)
    height = center[..., 2] - np.asarray(z, dtype=np.float64)
    ok = (rays[..., 2] < -MIN_RAY_DESCENT) & (height > 0)
    t = np.where(ok, height / np.where(ok, -rays[..., 2], 1.0), np.nan)
    return center[..., :2] + t[..., None] * rays[..., :2], ok
