"""The annotated MP4 as a sink: drawn and encoded in a background thread (write-behind).

Every decoded frame is written; a frame that was not analysed (``--analysis-fps``) shows the
overlay of the latest analysed frame.
"""

from __future__ import annotations

import time
from pathlib import Path

from mtvideo.outputs.render import FrameAnnotator, TrackDrawing
from mtvideo.pipeline.background import WriteBehind
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.video import VideoWriter
from mtvideo.video.frame import Frame


def drawings(traj: Trajectories) -> list[TrackDrawing]:
    """What the renderer draws of each track of one frame."""
    return [
        TrackDrawing(
            track_id=int(tid),
            box=traj.boxes[i],
            keypoints=traj.keypoints_px[i],
            distance_m=float(traj.distance_m[i]),
            bev_xy=traj.bev[i],
            pred_xy=traj.pred[i] if traj.predicted[i] else None,
        )
        for i, tid in enumerate(traj.track_ids)
    ]


class AnnotatedVideoSink:
    """``<stem>.annotated.mp4``; ``busy_s`` holds the render and encode time for the summary."""

    def __init__(self, path: Path, ctx: RunContext) -> None:
        self.path = path
        self._writer = VideoWriter(path, fps=ctx.fps, size=ctx.size)
        self._annotator = FrameAnnotator(ctx.camera, ctx.size, ctx.fps)
        self._latest: list[TrackDrawing] = []
        self.busy_s = {"render": 0.0, "write": 0.0}
        self._thread = WriteBehind(self._draw_and_write)

    @property
    def temp_path(self) -> Path:
        return self._writer.temp_path

    def _draw_and_write(self, item: tuple[Frame, list[TrackDrawing]]) -> None:
        frame, items = item
        t0 = time.perf_counter()
        image = self._annotator.draw(frame.image, items)
        t1 = time.perf_counter()
        self._writer.write(image, time_s=frame.time_s)
        self.busy_s["render"] += t1 - t0
        self.busy_s["write"] += time.perf_counter() - t1

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        if trajectories is not None:
            self._latest = drawings(trajectories)
        self._thread.submit((frame, self._latest))

    def finish(self, record: RunRecord) -> None:
        self._thread.finish()
        self._writer.finish()

    def commit(self) -> None:
        self._writer.commit()

    def abort(self) -> None:
        self._thread.close()
        self._writer.abort()


def open_video(path: Path, ctx: RunContext) -> AnnotatedVideoSink:
    return AnnotatedVideoSink(path, ctx)
