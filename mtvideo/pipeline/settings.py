"""Settings of ``mtvideo process``: one frozen object, the single source of defaults.

:class:`ProcessSettings` nests one group per stage: :class:`PoseSettings`, :class:`TrackerSettings`,
:class:`CameraSettings`, :class:`ModelSettings`, :class:`OutputSettings` and
:class:`ZoneSettings`. Every policy that changes the outputs is a named field: it is recorded in
``summary.json`` and in the manifest hash (:meth:`ProcessSettings.manifest_dict`), so a changed
policy redoes a video.
"""

from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

from mtvideo.camera import DEFAULT_HEIGHT_M, DEFAULT_HFOV_DEG, check_assumed_camera
from mtvideo.errors import InputError
from mtvideo.io_utils import file_digest
from mtvideo.pipeline.fusion import FeetModel
from mtvideo.tracking.poses import BoxPadding

FORMATS = ("csv", "parquet")
#: analyse at most this many frames a second (the model samples tracks at 2 Hz; the tracker and
#: the recall hold at the example clip's 7 fps: docs/analysis_rate.md)
DEFAULT_ANALYSIS_FPS = 7.0
#: the tracker settings that have their own option rather than --tracker-option
OWN_TRACKER_OPTIONS = ("det_thresh", "appearance", "cmc")
#: what ``--predictor`` takes
PREDICTORS = ("mt", "cv", "kalman")


@dataclass(frozen=True)
class PoseSettings:
    """Where the people come from.

    Attributes:
        backend: ``auto``, ``openpifpaf``, ``yolo`` or another registered backend.
        checkpoint: OpenPifpaf checkpoint name/path or YOLO weights path.
        imgsz: YOLO inference size (None: the backend's default for small pedestrians).
        poses_file: precomputed poses (OpenPifpaf JSON / mtvideo JSON lines) instead of a backend.
        keypoint_threshold: keypoints below this confidence count as missing for the model
            (None: the backend's own, ``PoseEstimator.model_keypoint_threshold``).
        runtime: what runs the YOLO network: ``auto`` (the default: the fastest compiled
            runtime installed on the CPU, OpenVINO, else PyTorch; :mod:`mtvideo.pose.runtimes`),
            ``torch``, ``openvino`` or ``onnxruntime``. OpenVINO gives PyTorch's people to
            1e-4 px in less wall time on two cores, within the memory target (docs/pose.md,
            "Compiled runtimes").
    """

    backend: str = "auto"
    checkpoint: str | None = None
    imgsz: int | None = None
    poses_file: Path | None = None
    keypoint_threshold: float | None = None
    runtime: str = "auto"

    def __post_init__(self) -> None:
        from mtvideo.pose.runtimes import RUNTIME_CHOICES

        if self.runtime not in RUNTIME_CHOICES:
            choices = ", ".join(RUNTIME_CHOICES)
            raise InputError(f"--runtime must be one of {choices}, got {self.runtime!r}")
        if self.keypoint_threshold is not None and not 0.0 <= self.keypoint_threshold < 1.0:
            raise InputError(f"--kp-threshold must be in [0, 1), got {self.keypoint_threshold}")


@dataclass(frozen=True)
class TrackerSettings:
    """The tracker and the offline completion of its tracks.

    Attributes:
        name: the tracker by registered name (:mod:`mtvideo.tracking.registry`).
        det_thresh: detection-score threshold for pose detections.
        appearance, cmc: Deep OC-SORT's keypoint-anchored colour cue (it repairs the identity
            swaps motion alone makes when people meet and turn, docs/tracking.md) and its
            camera-motion compensation (for moving cameras; on a static one it finds no motion).
        options: further settings of the tracker by name (for Deep OC-SORT the fields of
            :class:`~mtvideo.tracking.config.TrackerConfig`, e.g. ``{"max_age": 40}``).
        complete_tracks: offline, output every frame in which a confirmed track was matched,
            also those before its confirmation (:mod:`mtvideo.tracking.offline`).
        interpolate_gap_s: offline, bridge a track's gaps up to this long by interpolating its
            box and keypoints (0: off).
        box_padding: how a detection's box is drawn around its keypoints
            (:class:`~mtvideo.tracking.poses.BoxPadding`).
    """

    name: str = "deepocsort"
    det_thresh: float = 0.3
    appearance: bool = True
    cmc: bool = True
    options: dict = field(default_factory=dict)
    complete_tracks: bool = True
    interpolate_gap_s: float = 1.0
    box_padding: BoxPadding = field(default_factory=BoxPadding)

    def __post_init__(self) -> None:
        if not 0.0 <= self.det_thresh < 1.0:
            raise InputError(f"--det-thresh must be in [0, 1), got {self.det_thresh}")
        own = sorted(set(OWN_TRACKER_OPTIONS) & set(self.options))
        if own:
            raise InputError(f"--tracker-option {own[0]}: use --{own[0].replace('_', '-')}")
        if self.name == "deepocsort":  # refused here, before any frame, not by the tracker
            from mtvideo.tracking.config import check_tracker_options

            try:
                check_tracker_options(self.kwargs())
            except ValueError as exc:
                raise InputError(f"--tracker-option {exc}") from None
        if not 0.0 <= self.interpolate_gap_s <= 10.0:
            raise InputError(
                f"--interpolate-gap must be in [0, 10] s, got {self.interpolate_gap_s}"
            )

    def kwargs(self) -> dict[str, Any]:
        """Everything the tracker's constructor takes."""
        own = {name: getattr(self, name) for name in OWN_TRACKER_OPTIONS}
        return {**own, **self.options}


@dataclass(frozen=True)
class CameraSettings:
    """Where the camera comes from.

    Attributes:
        file: camera JSON file; always wins.
        self_calibration: without ``file``, estimate the camera from the people in the video
            (:mod:`mtvideo.calibration`); off, or when that fails: the level default camera.
        stature_m: the mean stature the self-calibration assumes.
        hfov_deg, height_m: the level default camera's field of view and height.
        ground_distance: ``U1,V1,U2,V2,METRES``, two image points on the ground and their
            distance: the scale of the self-calibration instead of the stature
            (:mod:`mtvideo.calibration.ground_distance`).
        scene_lines: the self-calibration also reads the scene's vertical edges (walls,
            poles), from the median of a few frames (:mod:`mtvideo.calibration.scene_lines`);
            on by default: it wins on both simulator seeds at the pipeline's analysis rate,
            with principal points off centre (docs/calibration.md); a scene without enough
            agreeing edges leaves the people alone.
    """

    file: Path | None = None
    self_calibration: bool = True
    stature_m: float = 1.70
    hfov_deg: float = DEFAULT_HFOV_DEG
    height_m: float = DEFAULT_HEIGHT_M
    ground_distance: str | None = None
    scene_lines: bool = True

    def __post_init__(self) -> None:
        if self.ground_distance is not None:
            from mtvideo.calibration.ground_distance import parse_ground_distance

            parse_ground_distance(self.ground_distance)
        if not 1.0 <= self.stature_m <= 2.5:
            raise InputError(f"--stature-m must be between 1.0 and 2.5 m, got {self.stature_m}")
        if self.file is None:  # refused here once, not by every video of a batch
            check_assumed_camera(self.hfov_deg, self.height_m)


@dataclass(frozen=True)
class ModelSettings:
    """Localization and prediction.

    Attributes:
        checkpoint: MonoTransmotion checkpoint (None: the shipped one).
        ground_fusion: with a known camera pose, place people where their feet are seen and fuse
            that with the network's position (:mod:`mtvideo.pipeline.fusion`).
        history_max_gap_s, history_forget_s: the 2 Hz histories bridge observation gaps up to
            this long and forget tracks unseen for this long (:mod:`mtvideo.pipeline.history`).
        feet: how the feet place a person on the ground and how that is weighed against the
            network (:class:`~mtvideo.pipeline.fusion.FeetModel`, fitted on the simulator).
        predictor: ``mt`` (the checkpoint's Transformer), ``cv`` (constant velocity) or
            ``kalman`` (a constant-velocity Kalman filter), all from the same 2 Hz ground
            positions. ``mt`` is the default, with or without a camera file: on the dev split
            with its camera file it beats both (README), and on simulated cameras of held-out
            walkers it beats both under the self-calibrated, the default and the true camera
            (``benchmarks/prediction_selfcal.py``, docs/model.md).
    """

    checkpoint: Path | None = None
    ground_fusion: bool = True
    history_max_gap_s: float = 0.75
    history_forget_s: float = 5.0
    feet: FeetModel = field(default_factory=FeetModel)
    predictor: str = "mt"

    def __post_init__(self) -> None:
        if self.predictor not in PREDICTORS:
            raise InputError(
                f"--predictor must be one of {', '.join(PREDICTORS)}, got {self.predictor!r}"
            )


@dataclass(frozen=True)
class OutputSettings:
    """What is written, and where.

    Attributes:
        dir: where the outputs go (None: next to the input video).
        formats: trajectory tables to write (``csv``, ``parquet``).
        video: write the annotated MP4.
        keypoints: add the 51 keypoint columns to the CSV (the Parquet file always has them).
        report: write the self-contained ``<stem>.report.html`` (and a folder's
            ``report.html``).
    """

    dir: Path | None = None
    formats: tuple[str, ...] = FORMATS
    video: bool = True
    keypoints: bool = False
    report: bool = True

    def __post_init__(self) -> None:
        formats = tuple(dict.fromkeys(f.strip().lower() for f in self.formats if f.strip()))
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats:
            raise InputError(f"--format takes csv and/or parquet, got {','.join(self.formats)!r}")
        object.__setattr__(self, "formats", formats)


@dataclass(frozen=True)
class ZoneSettings:
    """Counting lines and zones on the ground (docs/zones.md).

    Attributes:
        file: the zones JSON (:mod:`mtvideo.zones.model`); None: no crossings, zones or
            occupancy tables. It is read and checked here, before the first frame.
        bin_s: the occupancy table's time bin.
    """

    file: Path | None = None
    bin_s: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bin_s) and self.bin_s > 0):
            raise InputError(f"--bin-s must be > 0 seconds, got {self.bin_s}")
        if self.file is not None:
            from mtvideo.zones.model import read_zones

            read_zones(self.file)


@dataclass(frozen=True)
class ProcessSettings:
    """Everything that changes what ``process`` writes.

    Attributes:
        pose, tracker, camera, model, output, zones: the stages' settings.
        device: ``cpu``, ``cuda`` or ``auto`` for the networks.
        fps: frame-rate override for files whose header is wrong.
        start_s, end_s: process only this time window.
        analysis_fps: run pose, tracking and the model on a regular subset of frames at about
            this rate (0: every frame; a rate at or above the video's analyses every frame).
            The annotated MP4 keeps every frame; the tables have rows for analysed frames only.
        strict_decode: stop at the first undecodable frame (else such frames are skipped with
            one warning, and counted in the summary as ``input.frames_undecodable``).
        extra: not recorded; for callers' own bookkeeping.
    """

    pose: PoseSettings = field(default_factory=PoseSettings)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)
    model: ModelSettings = field(default_factory=ModelSettings)
    output: OutputSettings = field(default_factory=OutputSettings)
    zones: ZoneSettings = field(default_factory=ZoneSettings)
    device: str = "auto"
    fps: float | None = None
    start_s: float | None = None
    end_s: float | None = None
    analysis_fps: float = DEFAULT_ANALYSIS_FPS
    strict_decode: bool = False
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (self.analysis_fps >= 0 and math.isfinite(self.analysis_fps)):
            raise InputError(
                f"--analysis-fps must be 0 (every frame) or > 0, got {self.analysis_fps}"
            )
        if (self.fps, self.start_s, self.end_s) != (None, None, None):
            from mtvideo.video.reader import check_timing  # PyAV: only when there is a window

            check_timing(self.fps, self.start_s, self.end_s)

    def with_output_dir(self, folder: Path | None) -> ProcessSettings:
        return replace(self, output=replace(self.output, dir=folder))

    def manifest_dict(self) -> dict:
        """The settings that change the outputs (not where they go). The content of the files
        they name is recorded apart, by :meth:`input_files`."""
        out = self.as_dict()
        out["output"].pop("dir", None)
        out.pop("extra", None)
        # the FP32 runtimes give the same people (tests/test_pose_runtime_agreement.py)
        out["pose"].pop("runtime", None)
        return out

    def input_files(self) -> dict[str, Path]:
        """Every file besides the video whose content decides the outputs, by name. The manifest
        records each one's SHA-256, so an edited or swapped file redoes the video even at the same
        path: adding an input is one line here."""
        files = {
            "poses": self.pose.poses_file,
            "camera": self.camera.file,
            "zones": self.zones.file,
            "pose_weights": None if self.pose.poses_file else _pose_weights(self.pose),
            "model": self.model.checkpoint or _shipped_model(),
        }
        return {name: Path(path) for name, path in files.items() if path is not None}

    def input_digests(self) -> dict[str, str | None]:
        """SHA-256 of each of :meth:`input_files` (None for a file that cannot be read)."""
        out: dict[str, str | None] = {}
        for name, path in self.input_files().items():
            try:
                out[name] = file_digest(path)
            except OSError:
                out[name] = None
        return out

    def as_dict(self) -> dict:
        """Plain JSON types (paths as text), nested by stage; :meth:`from_dict` reads it back."""

        def plain(value: Any) -> Any:
            if isinstance(value, Path):
                return str(value)
            if isinstance(value, tuple):
                return list(value)
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            return value

        return plain(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, data: dict) -> ProcessSettings:
        """The settings :meth:`as_dict` wrote (e.g. sent to a batch worker)."""
        return from_plain(cls, data)


def from_plain(kind: Any, value: Any) -> Any:
    """``value`` in its JSON form (:meth:`ProcessSettings.as_dict`) back as the type ``kind``,
    read from the type hints: nested settings groups, paths, tuples; fields ``value`` lacks
    keep their defaults."""
    if value is None:
        return None
    if dataclasses.is_dataclass(kind) and isinstance(value, dict):
        hints = get_type_hints(kind)
        known = {f.name for f in fields(kind)}
        return kind(**{k: from_plain(hints[k], v) for k, v in value.items() if k in known})
    if isinstance(kind, types.UnionType) or get_origin(kind) is Union:
        options = [arg for arg in get_args(kind) if arg is not type(None)]
        return from_plain(options[0], value) if len(options) == 1 else value
    if kind is Path:
        return Path(value)
    if get_origin(kind) is tuple:
        return tuple(value)
    return value


def _pose_weights(pose: PoseSettings) -> Path | None:
    """The local weights file the pose backend loads: ``--checkpoint`` when it is a file (an
    OpenPifpaf release name is not), else the installed YOLO weights for ``yolo`` and ``auto``."""
    if pose.checkpoint is not None:
        path = Path(pose.checkpoint).expanduser()
        return path if path.is_file() else None
    if pose.backend in ("yolo", "auto"):
        from mtvideo.pose.weights import default_yolo_weights

        path = default_yolo_weights()
        return path if path.is_file() else None
    return None


def _shipped_model() -> Path | None:
    from mtvideo.paths import PACKAGE_WEIGHTS

    shipped = sorted(PACKAGE_WEIGHTS.glob("*.pt")) if PACKAGE_WEIGHTS.is_dir() else []
    return shipped[0] if shipped else None
