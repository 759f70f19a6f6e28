"""Settings of ``mtvideo process``: one frozen object, the single source of defaults."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from mtvideo.camera import DEFAULT_HEIGHT_M, DEFAULT_HFOV_DEG, check_assumed_camera
from mtvideo.errors import InputError
from mtvideo.io_utils import file_digest

FORMATS = ("csv", "parquet")
#: analyse at most this many frames a second (the model samples tracks at 2 Hz; the tracker and
#: the recall hold at the example clip's 7 fps: docs/analysis_rate.md)
DEFAULT_ANALYSIS_FPS = 7.0


@dataclass(frozen=True)
class ProcessSettings:
    """Everything that changes what ``process`` writes.

    Attributes:
        output_dir: where the outputs go (None: next to the input video).
        pose: pose backend, ``auto``, ``openpifpaf`` or ``yolo``.
        pose_checkpoint: OpenPifpaf checkpoint name/path or YOLO weights path.
        pose_imgsz: YOLO inference size (None: the backend's default for small pedestrians).
        poses_file: precomputed poses (OpenPifpaf JSON / mtvideo JSON lines) instead of a backend.
        device: ``cpu``, ``cuda`` or ``auto`` for the networks.
        camera: camera JSON file (None: a level camera with ``hfov_deg`` at ``camera_height_m``).
        fps: frame-rate override for files whose header is wrong.
        start_s, end_s: process only this time window.
        formats: trajectory tables to write (``csv``, ``parquet``).
        video: write the annotated MP4.
        keypoints: add the 51 keypoint columns to the CSV (the Parquet file always has them).
        model: MonoTransmotion checkpoint (None: the shipped one).
        det_thresh: tracker's detection-score threshold for pose detections.
        appearance, cmc: Deep OC-SORT's keypoint-anchored colour cue (it repairs the identity
            swaps motion alone makes when people meet and turn, docs/tracking.md) and its
            camera-motion compensation (for moving cameras; on a static one it finds no motion).
        ground_fusion: fuse the learned distance with the ankles' ground-plane position when the
            camera pose is known (see :mod:`mtvideo.pipeline.fusion`).
        analysis_fps: run pose, tracking and the model on a regular subset of frames at about
            this rate (0: every frame; a rate at or above the video's analyses every frame).
            The annotated MP4 keeps every frame; the tables have rows for analysed frames only.
        keypoint_threshold: keypoints below this confidence count as missing for the model
            (None: the pose backend's own, see ``PoseEstimator.model_keypoint_threshold``).
        tracker: the tracker by registered name (:mod:`mtvideo.tracking.registry`).
        tracker_options: further settings of that tracker by name (for Deep OC-SORT the fields
            of :class:`~mtvideo.tracking.config.TrackerConfig`, e.g. ``{"max_age": 40}``);
            ``det_thresh``, ``appearance`` and ``cmc`` have their own fields.
        complete_tracks: offline, output every frame in which a confirmed track was matched,
            also those before its confirmation (:mod:`mtvideo.tracking.offline`).
        interpolate_gap_s: offline, bridge a track's gaps up to this long by interpolating its
            box and keypoints (0: off).
        self_calibration: without ``camera``, estimate the camera from the people in the video
            (:mod:`mtvideo.calibration`); off: the level default camera of ``hfov_deg`` and
            ``camera_height_m``. ``stature_m`` is the mean stature the estimate assumes.
        history_max_gap_s, history_forget_s: the 2 Hz history bridges observation gaps up to
            this long and forgets tracks unseen for this long (:mod:`mtvideo.pipeline.history`).
    """

    output_dir: Path | None = None
    pose: str = "auto"
    pose_checkpoint: str | None = None
    pose_imgsz: int | None = None
    poses_file: Path | None = None
    device: str = "auto"
    camera: Path | None = None
    hfov_deg: float = DEFAULT_HFOV_DEG
    camera_height_m: float = DEFAULT_HEIGHT_M
    fps: float | None = None
    start_s: float | None = None
    end_s: float | None = None
    formats: tuple[str, ...] = FORMATS
    video: bool = True
    keypoints: bool = False
    model: Path | None = None
    det_thresh: float = 0.3
    appearance: bool = True
    cmc: bool = True
    ground_fusion: bool = True
    analysis_fps: float = DEFAULT_ANALYSIS_FPS
    keypoint_threshold: float | None = None
    tracker: str = "deepocsort"
    tracker_options: dict = field(default_factory=dict)
    complete_tracks: bool = True
    interpolate_gap_s: float = 1.0
    self_calibration: bool = True
    stature_m: float = 1.70
    history_max_gap_s: float = 0.75
    history_forget_s: float = 5.0
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        formats = tuple(dict.fromkeys(f.strip().lower() for f in self.formats if f.strip()))
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats:
            raise InputError(f"--format takes csv and/or parquet, got {','.join(self.formats)!r}")
        object.__setattr__(self, "formats", formats)
        if not 0.0 <= self.det_thresh < 1.0:
            raise InputError(f"--det-thresh must be in [0, 1), got {self.det_thresh}")
        if not (self.analysis_fps >= 0 and math.isfinite(self.analysis_fps)):
            raise InputError(
                f"--analysis-fps must be 0 (every frame) or > 0, got {self.analysis_fps}"
            )
        own = sorted({"det_thresh", "appearance", "cmc"} & set(self.tracker_options))
        if own:
            raise InputError(f"--tracker-option {own[0]}: use --{own[0].replace('_', '-')}")
        if not (0.0 <= self.interpolate_gap_s <= 10.0):
            raise InputError(
                f"--interpolate-gap must be in [0, 10] s, got {self.interpolate_gap_s}"
            )
        if not 1.0 <= self.stature_m <= 2.5:
            raise InputError(f"--stature-m must be between 1.0 and 2.5 m, got {self.stature_m}")
        if self.keypoint_threshold is not None and not 0.0 <= self.keypoint_threshold < 1.0:
            raise InputError(f"--kp-threshold must be in [0, 1), got {self.keypoint_threshold}")
        if self.camera is None:  # refused here once, not by every video of a batch
            check_assumed_camera(self.hfov_deg, self.camera_height_m)
        if (self.fps, self.start_s, self.end_s) != (None, None, None):
            from mtvideo.video.reader import check_timing  # PyAV: only when there is a window

            check_timing(self.fps, self.start_s, self.end_s)

    def manifest_dict(self) -> dict:
        """The settings that change the outputs (not where they go), with the camera file's
        content hash, so an edited camera file redoes the video."""
        out = self.as_dict()
        out.pop("output_dir", None)
        out.pop("extra", None)
        if self.camera is not None and Path(self.camera).is_file():
            out["camera_sha256"] = file_digest(Path(self.camera))
        return out

    def as_dict(self) -> dict:
        out = asdict(self)
        for key, value in out.items():
            if isinstance(value, Path):
                out[key] = str(value)
        return out
