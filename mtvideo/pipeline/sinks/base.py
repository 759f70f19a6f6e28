"""What every output of ``mtvideo process`` is: a :class:`Sink` fed frame by frame.

A sink writes its file under a temporary name. :meth:`Sink.finish` completes that file and
:meth:`Sink.commit` moves it into place; the :class:`~mtvideo.pipeline.outputs.OutputSet` finishes
every sink of a video before it commits any, so a failure anywhere leaves the earlier outputs
exactly as they were. :meth:`Sink.abort` discards the temporary file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from mtvideo.camera import Camera
    from mtvideo.pipeline.containers import Trajectories
    from mtvideo.pipeline.settings import ProcessSettings
    from mtvideo.video.frame import Frame


@dataclass(frozen=True)
class RunContext:
    """What a sink may need to know about the run when it opens."""

    video: Path
    settings: ProcessSettings
    camera: Camera
    size: tuple[int, int]
    fps: float
    pred_steps: int
    metadata: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunRecord:
    """What the run produced, handed to every sink when it finishes (the summary among it)."""

    summary: dict[str, Any]
    #: final path of every output of the set, by sink key
    outputs: dict[str, Path]
    #: temporary path of every output, by sink key (their sizes are final once finished)
    temps: dict[str, Path]


class Sink(Protocol):
    """One output file of a video."""

    path: Path

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        """Take one decoded frame; ``trajectories`` is None for frames that were not analysed
        (``--analysis-fps``): only the annotated video shows those."""

    @property
    def temp_path(self) -> Path:
        """Where the file is written until :meth:`commit`."""

    def finish(self, record: RunRecord) -> None:
        """Complete the temporary file."""

    def commit(self) -> None:
        """Move the finished file into place."""

    def abort(self) -> None:
        """Discard the temporary file (never raises)."""
