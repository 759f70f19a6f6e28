"""The pose stage: 17 COCO keypoints per person per frame.

* :class:`PoseEstimator` (``base``): one RGB frame in, a list of :class:`Person` out; backends
  ``openpifpaf`` (the paper's) and ``yolo`` (offline weights), chosen with
  :func:`select_estimator` (``--pose auto|openpifpaf|yolo``).
* :mod:`~mtvideo.pose.jsonio`: OpenPifpaf-style JSON import of precomputed poses and the JSON
  lines this stage writes; :func:`run_poses` runs the stage alone over a video.

Importing this package loads neither torch nor a backend; they load when an estimator is created.
"""

from mtvideo.pose.base import PoseEstimator, backend_names, create_estimator, register_backend
from mtvideo.pose.jsonio import PoseFrame, PoseJsonlWriter, iter_poses, read_pifpaf_json, read_poses
from mtvideo.pose.run import PoseRunSummary, run_poses
from mtvideo.pose.select import PoseSelection, pose_choices, select_estimator
from mtvideo.pose.types import COCO_KEYPOINTS, N_KEYPOINTS, Keypoint, Person, stack_people

__all__ = [
    "COCO_KEYPOINTS",
    "N_KEYPOINTS",
    "Keypoint",
    "Person",
    "PoseEstimator",
    "PoseFrame",
    "PoseJsonlWriter",
    "PoseRunSummary",
    "PoseSelection",
    "backend_names",
    "create_estimator",
    "iter_poses",
    "pose_choices",
    "read_pifpaf_json",
    "read_poses",
    "register_backend",
    "run_poses",
    "select_estimator",
    "stack_people",
]
