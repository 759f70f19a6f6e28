"""3D MOTChallenge ground truth: one row per person and frame with the ground position.

A line is ``frame, id, left, top, width, height, conf, x_world_m, y_world_m, z_world_m`` with
frames counted from 1 and boxes in (distorted) image pixels, as in the 3D MOT 2015 labels
(``../shared/data/clips/campus_walk.gt.txt``). Rows with ``conf`` 0 are "do not consider" rows
and are dropped, as TrackEval does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError
from mtvideo.tracking.mot_io import MotRows, parse_rows


@dataclass(frozen=True, eq=False)
class GroundTruth3D:
    """Parallel arrays of K rows sorted by (frame, id).

    Attributes:
        frames: (K,) GT frame numbers (from 1).
        ids: (K,) person ids.
        boxes: (K, 4) left, top, width, height in pixels.
        xy: (K, 2) ground position in the GT's world frame (metres).
    """

    frames: np.ndarray
    ids: np.ndarray
    boxes: np.ndarray
    xy: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)

    def as_mot(self) -> MotRows:
        """The 2D part, for the tracking metrics."""
        return MotRows(self.frames, self.ids, self.boxes, np.ones(len(self)))

    def person(self, pid: int) -> tuple[np.ndarray, np.ndarray]:
        """(frames, xy) of one person, frames increasing."""
        sel = self.ids == pid
        return self.frames[sel], self.xy[sel]


def read_gt3d(path: str | Path) -> GroundTruth3D:
    """Read a 3D MOTChallenge file; a one-line :class:`InputError` naming the line otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputError("ground-truth file not found", path)
    rows: list[list[float]] = []
    columns = (
        "frame, id, left, top, width, height, conf, x_world_m, y_world_m, z_world_m; "
        "a 2D MOTChallenge file has no ground positions"
    )
    for number, values in parse_rows(path, "ground-truth", 9, columns):
        if values[4] <= 0 or values[5] <= 0:
            raise InputError(f"line {number}: box width and height must be > 0", path)
        if values[6] != 0:
            rows.append(values)
    if not rows:
        raise InputError("ground-truth file has no rows", path)
    a = np.asarray(rows, np.float64)
    order = np.lexsort((a[:, 1], a[:, 0]))
    a = a[order]
    frames = a[:, 0].astype(np.int64)
    ids = a[:, 1].astype(np.int64)
    dup = (np.diff(frames) == 0) & (np.diff(ids) == 0)
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        raise InputError(f"person {ids[i]} appears twice in frame {frames[i]}", path)
    return GroundTruth3D(frames, ids, a[:, 2:6].copy(), a[:, 7:9].copy())
