"""The top-down plot of every trajectory as a sink: ``<stem>.bev.png``, drawn when the run ends.

Matplotlib takes about half a second to import; the sink imports it in a background thread when
it opens, so that this overlaps the pose network instead of adding to the end of the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mtvideo.io_utils import PendingFile
from mtvideo.pipeline.background import WarmUp
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.video.frame import Frame


def _import_matplotlib() -> None:
    """What :func:`~mtvideo.outputs.plot.plot_bev` imports first, in the same order."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot


def plot_bev(*args, **kwargs) -> None:
    """:func:`mtvideo.outputs.plot.plot_bev`."""
    from mtvideo.outputs.plot import plot_bev as draw

    draw(*args, **kwargs)


class BevPlotSink:
    def __init__(self, path: Path, ctx: RunContext) -> None:
        self.path = path
        self._ctx = ctx
        self._file = PendingFile(path)
        self._tmp = self._file.temp
        self._paths: dict[int, list[np.ndarray]] = {}
        self._warm = WarmUp(_import_matplotlib, "matplotlib")

    @property
    def temp_path(self) -> Path:
        return self._tmp

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        if trajectories is None:
            return
        for tid, xy in zip(trajectories.track_ids, trajectories.bev, strict=True):
            self._paths.setdefault(int(tid), []).append(xy)

    def finish(self, record: RunRecord) -> None:
        self._warm.wait()
        ctx = self._ctx
        plot_bev(
            self._tmp,
            {k: np.asarray(v) for k, v in self._paths.items()},
            ctx.camera,
            ctx.size,
            title=f"{ctx.video.name}: {len(self._paths)} tracks",
        )

    def commit(self) -> None:
        self._file.commit()

    def abort(self) -> None:
        self._warm.wait(timeout=10)
        self._file.discard()


def open_bev(path: Path, ctx: RunContext) -> BevPlotSink:
    return BevPlotSink(path, ctx)
