"""Camera calibration without a calibration file: from the people in the video, or from a few
measured ground points.

Main entry points: :func:`self_calibrate` (people → :class:`SelfCalibration`),
:func:`calibrate_from_points` (``u, v, x_m, y_m`` ground points → :class:`PointsCalibration`),
and the pose conversions :func:`simple_pose_of` / :func:`to_self_frame`. See
``docs/calibration.md``.
"""

from mtvideo.calibration.geometry import simple_pose_of, to_self_frame
from mtvideo.calibration.result import STATURE_MEAN_M, STATURE_SD_M, SelfCalibration
from mtvideo.calibration.selfcal import self_calibrate

__all__ = [
    "STATURE_MEAN_M",
    "STATURE_SD_M",
    "SelfCalibration",
    "self_calibrate",
    "simple_pose_of",
    "to_self_frame",
]
