"""Finding the videos of a batch: folders (recursively), globs and files.

A file counts as a video when FFmpeg opens it and finds a video stream that is not a still image,
whatever its extension. Files with a video extension are always kept, even when they cannot be
opened, so that a corrupt ``.mp4`` is reported instead of silently skipped. The order is stable
(sorted by path relative to its input root), and each video keeps that relative path so outputs can
mirror the input tree.
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass
from pathlib import Path

from mtvideo.errors import InputError

VIDEO_EXTENSIONS = frozenset(
    [
        ".mp4",
        ".m4v",
        ".mov",
        ".avi",
        ".mkv",
        ".webm",
        ".mpg",
        ".mpeg",
        ".ts",
        ".mts",
        ".m2ts",
        ".wmv",
        ".flv",
        ".3gp",
        ".ogv",
        ".mxf",
        ".dv",
        ".h264",
        ".hevc",
        ".y4m",
    ]
)
_STILL_FORMATS = ("image2", "_pipe", "gif", "apng", "webp")
_SKIP_EXTENSIONS = frozenset(
    [
        ".csv",
        ".parquet",
        ".json",
        ".jsonl",
        ".txt",
        ".md",
        ".png",
        ".jpg",
        ".jpeg",
        ".bmp",
        ".tif",
        ".tiff",
        ".gif",
        ".webp",
        ".py",
        ".pt",
        ".npz",
        ".log",
        ".zip",
        ".gz",
    ]
)


@dataclass(frozen=True, order=True)
class VideoJob:
    """One input video: its path and its path relative to the input root (for the output tree)."""

    rel: Path
    path: Path

    @property
    def name(self) -> str:
        return self.rel.as_posix()


#: mtvideo's own video outputs, never taken as inputs
OWN_OUTPUT_SUFFIX = ".annotated.mp4"


def looks_like_video(path: Path) -> bool:
    """True when ``path`` has a video extension, or FFmpeg finds a moving-picture stream in it."""
    if path.name.endswith(OWN_OUTPUT_SUFFIX):
        return False
    if path.suffix.lower() in VIDEO_EXTENSIONS:
        return True
    if path.suffix.lower() in _SKIP_EXTENSIONS or path.name.startswith("."):
        return False
    try:
        if path.stat().st_size == 0:
            return False
        import av

        with av.open(str(path)) as container:
            if not container.streams.video:
                return False
            fmt = container.format.name
            return not any(tag in fmt for tag in _STILL_FORMATS)
    except Exception:  # anything FFmpeg cannot open is not a video
        return False


def _walk(root: Path, skip: set[Path]) -> list[Path]:
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and here / d not in skip)
        found.extend(here / f for f in sorted(filenames))
    return found


def discover(inputs: list[str | Path], exclude: Path | None = None) -> list[VideoJob]:
    """Expand ``inputs`` (files, folders, glob patterns) into a sorted list of videos.

    ``exclude`` (the output folder) is never searched, so re-runs do not pick up their own MP4s.
    """
    skip = {exclude.resolve()} if exclude is not None else set()
    jobs: dict[Path, VideoJob] = {}
    for item in inputs:
        text = str(item)
        path = Path(text)
        if path.is_dir():
            for f in _walk(path, skip):
                if looks_like_video(f):
                    jobs.setdefault(f.resolve(), VideoJob(f.relative_to(path), f))
        elif glob.has_magic(text):
            base = Path(text.split("*")[0].split("?")[0].split("[")[0] or ".")
            base = base if base.is_dir() else base.parent
            matches = sorted(Path(m) for m in glob.glob(text, recursive=True))
            for f in matches:
                if f.is_file() and looks_like_video(f):
                    jobs.setdefault(f.resolve(), VideoJob(f.relative_to(base), f))
        elif path.exists() or path.suffix.lower() in VIDEO_EXTENSIONS:
            # explicit files are always taken: a missing or bad one is reported, not skipped
            jobs.setdefault(path.resolve(), VideoJob(Path(path.name), path))
        else:
            raise InputError("no such file, folder or glob match", path)
    ordered = sorted(jobs.values())
    _check_unique_outputs(ordered)
    return ordered


def output_stem(job: VideoJob) -> Path:
    """Output path stem of a job: its relative path without the extension."""
    return job.rel.with_suffix("")


def _check_unique_outputs(jobs: list[VideoJob]) -> None:
    seen: dict[Path, VideoJob] = {}
    for job in jobs:
        key = output_stem(job)
        if key in seen:
            raise InputError(
                f"two inputs would write the same outputs {key}.*: {seen[key].path} and "
                f"{job.path}; rename one, or process them into different --output folders"
            )
        seen[key] = job
