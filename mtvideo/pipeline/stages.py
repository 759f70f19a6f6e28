"""The per-frame chain of stages: people → tracks → trajectories, each timed.

``FrameStages.detect(frame, analysed)`` runs the pose source on an analysed frame (None for one
that is not analysed); it touches nothing else, so it may run in its own thread ahead of the rest,
as ``process_video`` runs it. ``FrameStages.push(frame, poses)`` runs the tracker and returns the
frames that are final now, each with its :class:`Trajectories` (None for a frame that was not
analysed). With offline completion (:mod:`mtvideo.tracking.offline`) a frame becomes final a
short lag later, once its tracks are complete; :meth:`FrameStages.flush` releases the rest at the
end. The track history (2 Hz windows) and the trajectory stage then run on the final frames in
order, so they only ever see the past.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from mtvideo.camera import Camera
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.history import TrackHistory
from mtvideo.pipeline.localize import TrajectoryStage
from mtvideo.pipeline.pose_sources import PoseSource
from mtvideo.pose.rule import kept_keypoints
from mtvideo.tracking.offline import OfflineCompletion, TrackedFrame
from mtvideo.tracking.poses import DEFAULT_PADDING, BoxPadding
from mtvideo.tracking.registry import Tracker
from mtvideo.tracking.types import Poses
from mtvideo.video.frame import Frame

STAGE_NAMES = ("decode", "pose", "track", "model", "render", "write")

Released = tuple[Frame, Trajectories | None]


class FrameStages:
    """Pose source → tracker (→ offline completion) → history → trajectory stage."""

    def __init__(
        self,
        poses: PoseSource,
        tracker: Tracker,
        history: TrackHistory,
        trajectories: TrajectoryStage,
        camera: Camera,
        offline: OfflineCompletion | None = None,
        box_padding: BoxPadding = DEFAULT_PADDING,
    ) -> None:
        self.poses = poses
        self.tracker = offline if offline is not None else tracker
        self.offline = offline
        self.history = history
        self.trajectories = trajectories
        self.camera = camera
        self.kp_threshold = poses.keypoint_threshold
        self.box_padding = box_padding
        self.times = dict.fromkeys(STAGE_NAMES, 0.0)

    def detect(self, frame: Frame, analysed: bool) -> Poses | None:
        """The people of an analysed frame as the tracker takes them; None when not analysed."""
        if not analysed:
            return None
        t0 = time.perf_counter()
        poses = Poses.from_people(self.poses(frame), self.box_padding)
        self.times["pose"] += time.perf_counter() - t0
        return poses

    def push(self, frame: Frame, poses: Poses | None) -> list[Released]:
        """Take the next decoded frame with its people from :meth:`detect` (None: the frame is
        not analysed); return the frames that are final now, in order."""
        analysed = poses is not None
        t1 = time.perf_counter()
        image = frame.image if analysed and self.tracker.needs_image else None
        if self.offline is not None:
            released = self.offline.push(frame, poses, image)
        elif poses is None:
            released = [TrackedFrame(frame, False)]
        else:
            tracks = self.tracker.update(poses, image)
            kps = poses.keypoints[tracks.det_index]
            released = [TrackedFrame(frame, True, tracks.ids, tracks.boxes, tracks.scores, kps)]
        self.times["track"] += time.perf_counter() - t1
        return self._trajectories(released)

    def flush(self) -> list[Released]:
        """The frames still held back, at the end of the video."""
        return self._trajectories(self.offline.flush() if self.offline is not None else [])

    def _trajectories(self, released: Iterable[TrackedFrame]) -> list[Released]:
        t0 = time.perf_counter()
        out = [(r.frame, self._one(r) if r.analysed else None) for r in released]
        self.times["model"] += time.perf_counter() - t0
        return out

    def _one(self, r: TrackedFrame) -> Trajectories:
        frame = r.frame
        if len(r.ids):
            per_track = self._localize(frame.time_s, r.ids, r.boxes, r.keypoints)
            out = Trajectories(
                frame.index, frame.time_s, r.ids, r.boxes, r.scores, r.keypoints, **per_track
            )
        else:
            out = Trajectories.empty(frame.index, frame.time_s, self.trajectories.pred_steps)
        self.history.forget_stale(frame.time_s)
        self.trajectories.positions.forget_stale(frame.time_s)
        return out

    def _localize(self, time_s: float, ids, boxes, kps_px: np.ndarray) -> dict:
        und = kps_px.copy()
        und[..., :2] = self.camera.undistort_pixels(kps_px[..., :2])
        und[~kept_keypoints(kps_px[..., 2], self.kp_threshold)] = 0.0
        for tid, k in zip(ids, und, strict=True):
            self.history.add(int(tid), time_s, k)
        wins = [self.history.window(int(tid), time_s) for tid in ids]
        windows = np.stack([w for w, _ in wins])
        lengths = np.array([n for _, n in wins], np.int64)
        return self.trajectories(ids, time_s, windows, lengths, boxes)
