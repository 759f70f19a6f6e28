"""A sink whose whole file is written when the run ends (JSON summaries, small tables)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from mtvideo.io_utils import PendingFile
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunRecord
from mtvideo.video.frame import Frame


class FinalFileSink:
    """Writes ``render(record, temp_path)`` at :meth:`finish`; subclasses may also collect rows."""

    def __init__(self, path: Path, render: Callable[[RunRecord, Path], None]) -> None:
        self.path = path
        self._render = render
        self._file = PendingFile(path)
        self._tmp = self._file.temp

    @property
    def temp_path(self) -> Path:
        return self._tmp

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        return None

    def finish(self, record: RunRecord) -> None:
        self._render(record, self._tmp)

    def commit(self) -> None:
        self._file.commit()

    def abort(self) -> None:
        self._file.discard()
