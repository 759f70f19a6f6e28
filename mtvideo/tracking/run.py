"""File-level tracking: MOTChallenge detections (and optionally the video) in, tracks out."""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open
from mtvideo.tracking.boxes import xywh_to_xyxy
from mtvideo.tracking.config import TrackerConfig
from mtvideo.tracking.mot_io import MotRows, read_mot, write_mot_line
from mtvideo.tracking.tracker import DeepOCSort
from mtvideo.video import open_video

log = logging.getLogger(__name__)
DEFAULT_FPS = 25.0


@dataclass(frozen=True)
class TrackRow:
    frame: int
    track_id: int
    box: np.ndarray  # x1, y1, x2, y2


@dataclass(frozen=True)
class TrackSummary:
    frames: int
    detections: int
    rows: int
    tracks: int
    seconds: float


def _video_frames(path: Path) -> tuple[Iterator[np.ndarray], float]:
    """The video's RGB images (decoded by :mod:`mtvideo.video`, as ``process`` decodes them) and
    the frame rate its header states (0 if none; ``--fps`` overrides it)."""
    reader = open_video(path)
    return (frame.image for frame in reader), reader.info.fps_stored


def track_detections(
    dets: MotRows,
    config: TrackerConfig | None = None,
    fps: float = DEFAULT_FPS,
    frames: Iterator[np.ndarray] | None = None,
    num_frames: int | None = None,
) -> list[TrackRow]:
    """Run the tracker over every frame 1..``num_frames`` (default: the last detection's frame).

    ``frames`` yields the RGB video frames from frame 1, for appearance and camera motion.
    """
    tracker = DeepOCSort(config or TrackerConfig(), fps=fps)
    slices = dets.frame_slices()
    empty = slice(0, 0)
    boxes_xyxy = xywh_to_xyxy(dets.boxes)
    out: list[TrackRow] = []
    for frame in range(1, (num_frames or dets.num_frames) + 1):
        image = next(frames, None) if frames is not None else None
        if frames is not None and image is None:
            log.warning("the video ends at frame %d: no appearance or CMC after it", frame - 1)
            frames = None
        rows = slices.get(frame, empty)
        tracks = tracker.update(boxes_xyxy[rows], dets.scores[rows], image)
        out.extend(
            TrackRow(frame, int(i), b) for i, b in zip(tracks.ids, tracks.boxes, strict=True)
        )
    return out


def track_file(
    dets_path: str | Path,
    out_path: str | Path,
    config: TrackerConfig | None = None,
    video: str | Path | None = None,
    fps: float | None = None,
    overwrite: bool = False,
) -> TrackSummary:
    """Track the detections in ``dets_path`` and write MOTChallenge tracks to ``out_path``."""
    config = config or TrackerConfig()
    dets_path, out_path = Path(dets_path), Path(out_path)
    if out_path.resolve() == dets_path.resolve():
        raise InputError("output would overwrite the detections file", out_path)
    if out_path.exists() and not overwrite:
        raise InputError("output exists (use --overwrite to replace it)", out_path)
    if not out_path.parent.is_dir():
        raise InputError("output folder does not exist", out_path.parent)
    if fps is not None and not (fps > 0 and np.isfinite(fps)):
        raise InputError(f"fps must be a positive number, got {fps}", dets_path)
    dets = read_mot(dets_path, "detections")
    frames = None
    if video is not None:
        if not Path(video).is_file():
            raise InputError("video not found", video)
        frames, video_fps = _video_frames(Path(video))
        if fps is None and video_fps > 0:
            fps = video_fps
    start = time.perf_counter()
    rows = track_detections(dets, config, fps or DEFAULT_FPS, frames)
    seconds = time.perf_counter() - start
    with atomic_open(out_path) as fh:
        for r in rows:
            write_mot_line(fh, r.frame, r.track_id, r.box)
    log.info("tracked %d frames in %.2f s", dets.num_frames, seconds)
    summary = TrackSummary(
        frames=dets.num_frames,
        detections=len(dets),
        rows=len(rows),
        tracks=len({r.track_id for r in rows}),
        seconds=seconds,
    )
    provenance = {
        "detections": str(dets_path),
        "video": None if video is None else str(video),
        "fps": fps or DEFAULT_FPS,
        "settings": dataclasses.asdict(config),
        "summary": dataclasses.asdict(summary),
        "versions": _versions(),
        "written": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    with atomic_open(provenance_path(out_path)) as fh:
        json.dump(provenance, fh, indent=2)
        fh.write("\n")
    return summary


def provenance_path(out_path: Path) -> Path:
    """Where :func:`track_file` records how ``out_path`` was made (``<name>.json`` beside it)."""
    return out_path.with_name(out_path.name + ".json")


def _versions() -> dict[str, str]:
    import cv2
    import scipy

    from mtvideo import __version__

    return {
        "mtvideo": __version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "opencv": cv2.__version__,
    }
