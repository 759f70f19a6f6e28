"""MOTChallenge text files: detections in, tracks out.

A line is ``frame, id, left, top, width, height, score[, x, y, z]`` with frames counted from 1.
Detection files have id −1; ground truth uses the score column as the "consider" flag.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from mtvideo.errors import InputError


@dataclass(frozen=True, eq=False)
class MotRows:
    """A MOTChallenge file as parallel arrays (K rows), in file order.

    Attributes:
        frames: (K,) int64 frame numbers (from 1, non-decreasing).
        ids: (K,) int64 object ids (−1 in detection files).
        boxes: (K, 4) float64 left, top, width, height.
        scores: (K,) float64 the 7th column (confidence; "consider" flag in ground truth).
    """

    frames: np.ndarray
    ids: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray

    @classmethod
    def from_tracks(cls, rows: list[tuple[int, int, np.ndarray]]) -> MotRows:
        """Rows of (frame, track id, box as left, top, right, bottom), score 1: a tracker's
        output in the form the scoring reads."""
        boxes = np.array([b for _, _, b in rows], np.float64).reshape(-1, 4)
        return cls(
            np.array([r[0] for r in rows], np.int64),
            np.array([r[1] for r in rows], np.int64),
            np.c_[boxes[:, :2], boxes[:, 2:] - boxes[:, :2]],
            np.ones(len(rows)),
        )

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def num_frames(self) -> int:
        return int(self.frames.max()) if len(self.frames) else 0

    def frame_slices(self) -> dict[int, slice]:
        """Frame number → the slice of its rows (frames are sorted)."""
        out: dict[int, slice] = {}
        if not len(self.frames):
            return out
        starts = np.flatnonzero(np.diff(self.frames, prepend=self.frames[0] - 1))
        ends = np.append(starts[1:], len(self.frames))
        for s, e in zip(starts, ends, strict=True):
            out[int(self.frames[s])] = slice(int(s), int(e))
        return out


COLUMNS_2D = "frame, id, left, top, width, height, score"


def parse_rows(
    path: Path, what: str, count: int, columns: str
) -> Iterator[tuple[int, list[float]]]:
    """(line number, the first ``count`` numbers) of every non-empty line of a MOTChallenge-style
    file; a one-line :class:`InputError` naming the file and line for a short line, a value that
    is not a finite number or a frame that is not an integer ≥ 1."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} file ({exc.__class__.__name__})", path) from exc
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.replace(" ", "").split(",")
        if len(fields) < count:
            raise InputError(
                f"line {number}: expected at least {count} comma-separated values "
                f"({columns}), got {len(fields)}",
                path,
            )
        try:
            values = [float(v) for v in fields[:count]]
        except ValueError:
            raise InputError(
                f"line {number}: not a number in {line.strip()[:60]!r}", path
            ) from None
        if not all(np.isfinite(values)):
            raise InputError(f"line {number}: non-finite value in {line.strip()[:60]!r}", path)
        if values[0] != int(values[0]) or values[0] < 1:
            raise InputError(f"line {number}: frame must be an integer ≥ 1, got {fields[0]}", path)
        yield number, values


def read_mot(
    path: str | Path, what: str = "detections", ordered: bool = True, allow_empty: bool = False
) -> MotRows:
    """Read a MOTChallenge file; one-line :class:`InputError` naming the file (and line) on any
    problem: a missing or empty file, a malformed line, a frame < 1, or (with ``ordered``, as
    for detections to track) frames out of order. Without ``ordered`` (ground truth is often
    sorted by id) the rows are sorted by frame, stably."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} file not found", path)
    frames, ids, boxes, scores = [], [], [], []
    last_frame = 0
    for number, values in parse_rows(path, what, 7, COLUMNS_2D):
        frame = values[0]
        if values[4] < 0 or values[5] < 0:
            raise InputError(f"line {number}: negative box width or height", path)
        if ordered and frame < last_frame:
            raise InputError(
                f"line {number}: frame {int(frame)} after frame {last_frame}; "
                "frames must be in increasing order (sort the file by its first column)",
                path,
            )
        last_frame = int(frame)
        frames.append(int(frame))
        ids.append(int(values[1]))
        boxes.append(values[2:6])
        scores.append(values[6])
    if not frames and not allow_empty:
        raise InputError(f"{what} file is empty", path)
    order = np.argsort(np.asarray(frames, np.int64), kind="stable")
    return MotRows(
        np.asarray(frames, np.int64)[order],
        np.asarray(ids, np.int64)[order],
        np.asarray(boxes, np.float64).reshape(-1, 4)[order],
        np.asarray(scores, np.float64)[order],
    )


def write_mot_line(fh: IO[str], frame: int, track_id: int, box_xyxy: np.ndarray) -> None:
    """One MOTChallenge result line ``frame, id, left, top, w, h, 1, -1, -1, -1``."""
    x1, y1, x2, y2 = (float(v) for v in box_xyxy)
    fh.write(f"{frame},{track_id},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},1,-1,-1,-1\n")
