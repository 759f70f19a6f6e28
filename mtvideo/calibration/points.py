"""Calibration from a few measured ground points: ``u, v, x_m, y_m`` → a full camera pose.

With intrinsics (a camera file's ``K`` and ``dist``) the pose is OpenCV's ``solvePnP`` on the
planar points (IPPE, then Levenberg-Marquardt). Without, the focal length is estimated jointly
(square pixels, principal point at the image centre): a first value from the ground homography's
orthogonality constraints, then one least-squares fit of focal and pose to the reprojection error.
The world frame is the points' own (metres, ground Z = 0).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mtvideo.calibration.geometry import intrinsics, simple_pose_of
from mtvideo.camera import Camera
from mtvideo.errors import InputError

MIN_POINTS = 4
_COLUMNS = ("u", "v", "x_m", "y_m")
#: a fit whose reprojection RMS is above this is refused: measured points fit the example clip's
#: camera to 0.23 px, a single sign typo among its 6 points gives 12-1e9 px
MAX_RMS_PX = 3.0


def read_points(path: str | Path) -> np.ndarray:
    """(N, 4) rows ``u, v, x_m, y_m`` of a CSV file (header optional, ``#`` comments)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("points file not found", path)
    rows: list[list[float]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError("points file is not a text CSV", path) from None
    for line_no, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        if [c.lower() for c in cells[:4]] == list(_COLUMNS):
            continue
        if len(cells) < 4:
            raise InputError(f"line {line_no}: need 4 columns u,v,x_m,y_m, got {len(cells)}", path)
        try:
            values = [float(c) for c in cells[:4]]
        except ValueError:
            raise InputError(f"line {line_no}: u,v,x_m,y_m must be numbers", path) from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"line {line_no}: non-finite number", path)
        rows.append(values)
    if len(rows) < MIN_POINTS:
        raise InputError(f"need at least {MIN_POINTS} ground points, got {len(rows)}", path)
    pts = np.asarray(rows, dtype=np.float64)
    spread = np.linalg.svd(pts[:, 2:] - pts[:, 2:].mean(0), compute_uv=False)
    if spread[-1] < 1e-3 * max(spread[0], 1e-9):
        raise InputError("the ground points lie on one line; spread them over an area", path)
    return pts


@dataclass(frozen=True)
class PointsCalibration:
    """A camera solved from ground points, and how well it reprojects them."""

    camera: Camera
    errors_px: np.ndarray  # (N,) reprojection error of each point
    focal_source: str  # "camera file" or "estimated jointly"

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(self.errors_px**2)))

    def describe(self) -> dict:
        h, p, r = simple_pose_of(self.camera)
        return {
            "method": "points",
            "n_points": len(self.errors_px),
            "focal_px": round(float(self.camera.K[0, 0]), 3),
            "focal_source": self.focal_source,
            "reprojection_rms_px": round(self.rms_px, 3),
            "reprojection_max_px": round(float(self.errors_px.max()), 3),
            "height_m": round(h, 4),
            "pitch_deg": round(p, 4),
            "roll_deg": round(r, 4),
        }

    def to_json(self) -> dict:
        """The camera file (full pose) that ``--camera`` reads, plus ``source`` and details."""
        cam = self.camera
        out = {
            "image_size": list(cam.image_size) if cam.image_size else None,
            "K": np.round(cam.K, 4).tolist(),
            "R_world_from_cam": np.round(cam.R_world_from_cam, 8).tolist(),
            "camera_center_world_m": np.round(cam.center_world, 5).tolist(),
            "source": cam.source,
            "calibration": self.describe(),
        }
        if cam.dist is not None:
            out["dist"] = cam.dist.tolist()
        return out


def calibrate_from_points(
    points: np.ndarray,
    image_size: tuple[int, int],
    K: np.ndarray | None = None,
    dist: np.ndarray | None = None,
    source: str = "points",
) -> PointsCalibration:
    """Solve the camera from ``points`` (N, 4) ``u, v, x_m, y_m``; see the module."""
    import cv2

    pts = np.asarray(points, dtype=np.float64)
    uv = pts[:, :2].copy()
    obj = np.c_[pts[:, 2:4], np.zeros(len(pts))]
    if K is None:
        focal, rvec, tvec = _joint_focal(uv, obj, image_size)
        K = intrinsics(focal, image_size)
        dist = None
        how = "estimated jointly"
    else:
        K = np.asarray(K, dtype=np.float64)
        rvec, tvec = _pnp(uv, obj, K, dist)
        how = "camera file"
    Rcw, _ = cv2.Rodrigues(rvec)
    R = Rcw.T
    C = (-R @ tvec.reshape(3)).reshape(3)
    cam = Camera(
        K=K,
        R_world_from_cam=R,
        center_world=C,
        dist=None if dist is None else np.asarray(dist),
        image_size=(int(image_size[0]), int(image_size[1])),
        source=f"{source} ({len(pts)} ground points, focal {how})",
        pose_known=True,
    )
    proj, _ = cam.project(obj)
    return PointsCalibration(cam, np.linalg.norm(proj - uv, axis=1), how)


def _point(pts: np.ndarray, i: int) -> str:
    u, v, x, y = (float(c) for c in pts[i])
    return f"point {i + 1} (u={u:g}, v={v:g}, x_m={x:g}, y_m={y:g})"


def check_points_in_image(pts: np.ndarray, image_size: tuple[int, int], path: Path) -> None:
    """Refuse points outside the video's image, naming the farthest one."""
    w, h = image_size
    uv = np.asarray(pts, dtype=np.float64)[:, :2]
    outside = np.maximum(np.maximum(-uv, uv - [w, h]), 0.0).max(axis=1)
    if outside.max() > 0:
        worst = int(np.argmax(outside))
        raise InputError(
            f"{_point(pts, worst)} lies outside the {w}x{h} image; u, v are pixels in the video",
            path,
        )


def check_fit(result: PointsCalibration, pts: np.ndarray, path: Path) -> None:
    """Refuse a fit that cannot be a measured camera: reprojection RMS above
    :data:`MAX_RMS_PX` or a camera on or below the ground; names the worst-fitting point."""
    worst = _point(pts, int(np.argmax(result.errors_px)))
    error = float(result.errors_px.max())
    z = float(result.camera.center_world[2])
    if not math.isfinite(result.rms_px) or result.rms_px > MAX_RMS_PX:
        raise InputError(
            f"the fit reprojects the points with {result.rms_px:.3g} px RMS (at most "
            f"{MAX_RMS_PX:g} px are accepted); worst {worst}, {error:.3g} px off: check its "
            "numbers and signs",
            path,
        )
    if z <= 0:
        raise InputError(
            f"the fit puts the camera at Z = {z:.3g} m, on or below the ground: are x_m or y_m "
            f"mirrored (x, y, up must be right-handed)? worst {worst}, {error:.3g} px off",
            path,
        )


def _pnp(uv: np.ndarray, obj: np.ndarray, K: np.ndarray, dist: np.ndarray | None):
    import cv2

    d = None if dist is None else np.asarray(dist, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, uv, K, d, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        ok, rvec, tvec = cv2.solvePnP(obj, uv, K, d, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise InputError("solvePnP found no camera pose for these ground points")
    rvec, tvec = cv2.solvePnPRefineLM(obj, uv, K, d, rvec, tvec)
    return rvec, tvec


def _homography_focal(uv: np.ndarray, obj: np.ndarray, image_size: tuple[int, int]) -> float:
    """Focal from the ground homography: its first two columns are K·r1, K·r2 up to scale."""
    import cv2

    c = np.array([image_size[0] / 2, image_size[1] / 2])
    H, _ = cv2.findHomography(obj[:, :2], uv - c, 0)
    if H is None:
        raise InputError("the ground points give no homography (collinear or duplicated?)")
    h1, h2 = H[:, 0], H[:, 1]
    # r1·r2 = 0 and |r1| = |r2| with K = diag(f, f, 1): linear in w = 1/f²
    a = np.array([h1[0] * h2[0] + h1[1] * h2[1], h1[0] ** 2 + h1[1] ** 2 - h2[0] ** 2 - h2[1] ** 2])
    b = -np.array([h1[2] * h2[2], h1[2] ** 2 - h2[2] ** 2])
    w = float(a @ b) / float(a @ a) if float(a @ a) > 0 else -1.0
    if w <= 0:
        return float(max(image_size))  # degenerate (fronto-parallel): a 53° start
    return 1.0 / math.sqrt(w)


def _joint_focal(uv: np.ndarray, obj: np.ndarray, image_size: tuple[int, int]):
    import cv2
    from scipy.optimize import least_squares

    f0 = _homography_focal(uv, obj, image_size)
    starts = [f0 * s for s in (1.0, 0.7, 1.4)]
    best = None
    for fs in starts:
        rvec, tvec = _pnp(uv, obj, intrinsics(fs, image_size), None)

        def resid(x):
            K = intrinsics(math.exp(x[0]), image_size)
            proj, _ = cv2.projectPoints(obj, x[1:4], x[4:7], K, None)
            return (proj.reshape(-1, 2) - uv).ravel()

        sol = least_squares(resid, np.r_[math.log(fs), rvec.ravel(), tvec.ravel()], method="lm")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    return math.exp(best.x[0]), best.x[1:4].reshape(3, 1), best.x[4:7].reshape(3, 1)
