"""Run the pose stage alone over a video: the typed function behind ``mtvideo poses``.

Output: OpenPifpaf-style JSON lines (see :mod:`mtvideo.pose.jsonio`) and, beside it,
``<output>.meta.json`` with the provenance (command, video, backend, settings, versions, timing).
Both are written atomically and checked before any work starts; existing files are replaced only
with ``overwrite=True``.
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from mtvideo import __version__
from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open
from mtvideo.pose.base import PoseEstimator
from mtvideo.pose.jsonio import PoseJsonlWriter
from mtvideo.pose.select import PoseSelection

#: progress callback: (frames done, frames expected)
ProgressFn = Callable[[int, int], None]


def metadata_path(output: str | Path) -> Path:
    """The provenance file written beside ``output``."""
    output = Path(output)
    return output.with_name(output.name + ".meta.json")


def check_output(path: str | Path, overwrite: bool = False) -> Path:
    """Fail early (:class:`InputError`) when ``path`` cannot be written or would be overwritten."""
    path = Path(path)
    if path.is_dir():
        raise InputError("output is a folder, not a file", path)
    if not path.parent.is_dir():
        raise InputError(f"output folder {path.parent} does not exist", path)
    if path.exists() and not overwrite:
        raise InputError("output exists; pass --overwrite to replace it", path)
    return path


@dataclass(frozen=True)
class PoseRunSummary:
    """What :func:`run_poses` did."""

    video: Path
    output: Path
    metadata: Path
    frames: int
    people: int
    seconds: float
    pose: dict[str, Any] = field(default_factory=dict)

    @property
    def people_per_frame(self) -> float:
        return self.people / self.frames if self.frames else 0.0

    @property
    def seconds_per_frame(self) -> float:
        return self.seconds / self.frames if self.frames else 0.0


def _batches(items: Iterable[Any], size: int) -> Iterator[list[Any]]:
    batch: list[Any] = []
    for item in items:
        batch.append(item)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch


def run_poses(
    video: str | Path,
    output: str | Path,
    pose: PoseSelection | PoseEstimator,
    *,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    batch_size: int = 1,
    overwrite: bool = False,
    progress: ProgressFn | None = None,
    command: list[str] | None = None,
) -> PoseRunSummary:
    """Estimate poses on every frame of ``video`` and write them to ``output`` (JSON lines).

    Args:
        video: the input video.
        output: the JSON-lines file to write; ``<output>.meta.json`` is written beside it.
        pose: the backend (from :func:`mtvideo.pose.select.select_estimator`, or any estimator).
        fps: frame rate override for files whose header is wrong.
        start_s, end_s: only frames whose time lies in ``[start_s, end_s)``.
        batch_size: frames per backend call.
        overwrite: replace existing output files.
        progress: called after each batch with (frames done, frames expected).
        command: the command line to record (default ``sys.argv``).
    """
    from mtvideo.video import open_video

    if batch_size < 1:
        raise InputError(f"--batch-size must be at least 1, got {batch_size}")
    output = check_output(output, overwrite)
    meta_path = check_output(metadata_path(output), overwrite)
    selection = pose if isinstance(pose, PoseSelection) else PoseSelection(pose, pose.name)
    estimator = selection.estimator
    started = datetime.now(UTC)
    t0 = time.perf_counter()
    with open_video(video, fps=fps, start_s=start_s, end_s=end_s) as reader:
        expected = reader.expected_frames()
        with PoseJsonlWriter(output) as sink:
            for batch in _batches(reader, batch_size):
                people = estimator.batch([frame.image for frame in batch])
                for frame, found in zip(batch, people, strict=True):
                    sink.write(frame.index, frame.time_s, found)
                if progress is not None:
                    progress(sink.frames, expected)
            seconds = time.perf_counter() - t0
            summary = PoseRunSummary(
                video=Path(video),
                output=output,
                metadata=meta_path,
                frames=sink.frames,
                people=sink.people,
                seconds=seconds,
                pose=selection.describe(),
            )
            record = {
                "mtvideo": __version__,
                "stage": "poses",
                "format": "openpifpaf-jsonl",
                "command": list(sys.argv if command is None else command),
                "created_utc": started.isoformat(timespec="seconds"),
                "python": platform.python_version(),
                "video": {**reader.info.as_dict(), "fps_used": reader.fps},
                "frame_range_s": [start_s, end_s],
                "pose": summary.pose,
                "frames": summary.frames,
                "people": summary.people,
                "seconds": round(seconds, 3),
            }
            with atomic_open(meta_path) as fh:
                json.dump(record, fh, indent=2, default=str)
                fh.write("\n")
    return summary
