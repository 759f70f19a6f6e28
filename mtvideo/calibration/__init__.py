"""Camera calibration without a calibration file: from the people in the video, or from a few
measured ground points.

Main entry points: :func:`self_calibrate` (people → :class:`SelfCalibration`),
:func:`calibrate_from_points` (``u, v, x_m, y_m`` ground points → :class:`PointsCalibration`),
and the pose conversions :func:`simple_pose_of` / :func:`to_self_frame`. See
``docs/calibration.md``. The names are imported on first use: the geometry is needed without
SciPy (the HTML report shows every camera's pose), the estimation brings SciPy in.
"""

from mtvideo.lazy import lazy_getattr

__all__ = [
    "STATURE_MEAN_M",
    "STATURE_SD_M",
    "SelfCalibration",
    "self_calibrate",
    "simple_pose_of",
    "to_self_frame",
]

_WHERE = {
    "STATURE_MEAN_M": "result",
    "STATURE_SD_M": "result",
    "SelfCalibration": "result",
    "self_calibrate": "selfcal",
    "simple_pose_of": "geometry",
    "to_self_frame": "geometry",
}
__getattr__ = lazy_getattr(__name__, _WHERE)
