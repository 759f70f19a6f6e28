"""The people the calibration pass found, kept on disk for the main pass.

Without a camera file the pose network runs on every analysed frame before the main pass, so that
the self-calibration sees every person (:mod:`mtvideo.pipeline.self_calibration`). Their people
go to an anonymous temporary file (deleted when closed, or by the system if the process dies) and
are read back in order, so a long video costs disk, not memory, and no frame goes through the
network twice.
"""

from __future__ import annotations

import pickle
import tempfile
from typing import Any

from mtvideo.pipeline.pose_sources import PoseSource
from mtvideo.pose.types import Person
from mtvideo.video.frame import Frame


class PoseSpill:
    """Frames' people appended in order to a temporary file."""

    def __init__(self) -> None:
        self._file = tempfile.TemporaryFile(prefix="mtvideo-poses-")  # noqa: SIM115 - closed by close()
        self.frames = 0

    def write(self, index: int, people: list[Person]) -> None:
        pickle.dump((index, people), self._file, protocol=pickle.HIGHEST_PROTOCOL)
        self.frames += 1

    def read(self):
        """``(index, people)`` of every written frame, in order (once)."""
        self._file.flush()
        self._file.seek(0)
        for _ in range(self.frames):
            yield pickle.load(self._file)

    def close(self) -> None:
        self._file.close()


class SpilledPoses:
    """A pose source that answers from a :class:`PoseSpill` (frames asked for in order) and asks
    ``source`` for any frame the spill does not hold.

    ``pose_s`` is the time the pose source took in the calibration pass, which the main pass's
    timings add (its own pose calls are then file reads)."""

    def __init__(self, source: PoseSource, spill: PoseSpill, pose_s: float) -> None:
        self._source = source
        self._spill = spill
        self._records = spill.read()
        self._next: tuple[int, list[Person]] | None = None
        self.pose_s = pose_s
        self.keypoint_threshold = source.keypoint_threshold

    def __call__(self, frame: Frame) -> list[Person]:
        while self._next is None or self._next[0] < frame.index:
            self._next = next(self._records, None)
            if self._next is None:
                return self._source(frame)
        if self._next[0] == frame.index:
            return self._next[1]
        return self._source(frame)

    def describe(self) -> dict[str, Any]:
        return self._source.describe()

    def close(self) -> None:
        self._spill.close()

    def __getattr__(self, name: str) -> Any:  # e.g. PosesFileSource.warn_coverage
        return getattr(self._source, name)
