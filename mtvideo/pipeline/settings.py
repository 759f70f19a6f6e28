"""Settings of ``mtvideo process``: one frozen object, the single source of defaults."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

from mtvideo.camera import DEFAULT_HEIGHT_M, DEFAULT_HFOV_DEG, check_assumed_camera
from mtvideo.errors import InputError

FORMATS = ("csv", "parquet")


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
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        formats = tuple(dict.fromkeys(f.strip().lower() for f in self.formats if f.strip()))
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats:
            raise InputError(f"--format takes csv and/or parquet, got {','.join(self.formats)!r}")
        object.__setattr__(self, "formats", formats)
        if not 0.0 <= self.det_thresh < 1.0:
            raise InputError(f"--det-thresh must be in [0, 1), got {self.det_thresh}")
        if self.camera is None:  # refused here once, not by every video of a batch
            check_assumed_camera(self.hfov_deg, self.camera_height_m)
        if (self.fps, self.start_s, self.end_s) != (None, None, None):
            from mtvideo.video.reader import check_timing  # PyAV: only when there is a window

            check_timing(self.fps, self.start_s, self.end_s)

    def as_dict(self) -> dict:
        out = asdict(self)
        for key, value in out.items():
            if isinstance(value, Path):
                out[key] = str(value)
        return out
