"""Offline completion of tracks: what an online tracker knows only later, written where it belongs.

``mtvideo process`` reads a whole file, so it may use the near future of a track. An online
tracker outputs a track only after ``min_hits`` consecutive matches, and again ``min_hits``
matches after every miss; it outputs nothing for the frames in which the detector missed the
person. :class:`OfflineCompletion` holds the tracker's results for a short lag and then releases
each frame with

* every frame in which a track that is confirmed (now or within the lag) was matched to a
  detection, also the frames before its confirmation (``complete``), and
* the frames of a gap of at most ``max_gap_s`` between two matches of the same track, with box
  and keypoints interpolated linearly in time and an empty score (``max_gap_s`` > 0), as OC-SORT's
  offline post-processing does.

It needs a tracker that reports its per-frame matches (``matches``, as
:class:`~mtvideo.tracking.tracker.DeepOCSort` does).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from mtvideo.tracking.types import Poses


@dataclass
class TrackedFrame:
    """One released frame: its tracks (M) with boxes, scores and keypoints in pixels."""

    frame: object  # mtvideo.video.frame.Frame
    analysed: bool
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    scores: np.ndarray = field(default_factory=lambda: np.zeros(0))
    keypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 17, 3)))


@dataclass
class _Entry:
    frame: object
    time_s: float
    analysed: bool
    poses: Poses | None = None
    matches: dict[int, int] = field(default_factory=dict)  # internal id -> detection index


class OfflineCompletion:
    """Delay a tracker's output to complete its tracks (see the module docstring).

    Args:
        tracker: a tracker with ``update(poses, image)`` and a ``matches`` list after each
            update (``(internal id, public id or None, detection index)``).
        fps: the analysed frame rate.
        min_hits: the tracker's confirmation count (sets the lag).
        complete: output the matched frames of a track from its birth, not from confirmation.
        max_gap_s: longest gap between two matches that is bridged by interpolation (0: none).
    """

    def __init__(
        self, tracker, fps: float, min_hits: int, complete: bool = True, max_gap_s: float = 1.0
    ) -> None:
        self.tracker = tracker
        self.complete = complete
        self.max_gap_s = max_gap_s
        self._slack = 0.5 / fps
        self.lag = max(1, min_hits) + (math.ceil(max_gap_s * fps) if max_gap_s > 0 else 0)
        self._buffer: deque[_Entry] = deque()
        self._analysed_waiting = 0
        self._public: dict[int, int] = {}  # internal id -> public id
        self._confirmed_at: dict[int, float] = {}  # internal id -> time it was first output
        self._last: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}  # released: t, box, kps

    @property
    def needs_image(self) -> bool:
        return self.tracker.needs_image

    def describe(self) -> dict:
        return {
            **self.tracker.describe(),
            "offline_complete": self.complete,
            "offline_max_gap_s": self.max_gap_s,
        }

    def push(self, frame, poses: Poses | None, image) -> list[TrackedFrame]:
        """Take the next frame (``poses`` None: not analysed); return the frames now final."""
        entry = _Entry(frame, frame.time_s, poses is not None, poses)
        if poses is not None:
            self.tracker.update(poses, image)
            for uid, public, det in self.tracker.matches:
                entry.matches[uid] = det
                if public is not None and uid not in self._public:
                    self._public[uid] = public
                    self._confirmed_at[uid] = frame.time_s
            self._analysed_waiting += 1
        self._buffer.append(entry)
        out = []
        while self._buffer and self._analysed_waiting > self.lag:
            out.append(self._release())
        return out

    def flush(self) -> list[TrackedFrame]:
        """Release every frame still held (at the end of the video)."""
        return [self._release() for _ in range(len(self._buffer))]

    def _release(self) -> TrackedFrame:
        e = self._buffer.popleft()
        if not e.analysed:
            return TrackedFrame(e.frame, False)
        self._analysed_waiting -= 1
        rows: dict[int, tuple[np.ndarray, float, np.ndarray]] = {}
        for uid, det in e.matches.items():
            public = self._public.get(uid)
            if public is None or (not self.complete and e.time_s < self._confirmed_at[uid]):
                continue
            box, kps = e.poses.boxes[det], e.poses.keypoints[det]
            rows[public] = (box, float(e.poses.scores[det]), kps)
            self._last[uid] = (e.time_s, box, kps)
        if self.max_gap_s > 0:
            for uid, public in self._public.items():
                if public not in rows:
                    bridged = self._interpolate(uid, e.time_s)
                    if bridged is not None:
                        rows[public] = bridged
        if not rows:
            return TrackedFrame(e.frame, True)
        ids = np.array(sorted(rows), np.int64)
        return TrackedFrame(
            e.frame,
            True,
            ids,
            np.stack([rows[i][0] for i in ids]).astype(np.float64),
            np.array([rows[i][1] for i in ids], np.float64),
            np.stack([rows[i][2] for i in ids]).astype(np.float64),
        )

    def _interpolate(self, uid: int, t: float) -> tuple[np.ndarray, float, np.ndarray] | None:
        last = self._last.get(uid)
        if last is None:
            return None
        t0, box0, kps0 = last
        nxt = next(((x.time_s, x) for x in self._buffer if uid in x.matches), None)
        if nxt is None:
            return None
        t1, later = nxt
        if t1 - t0 > self.max_gap_s + self._slack:
            return None
        det = later.matches[uid]
        box1, kps1 = later.poses.boxes[det], later.poses.keypoints[det]
        w = (t - t0) / (t1 - t0)
        kps = kps0 * (1 - w) + kps1 * w
        both = (kps0[:, 2] > 0) & (kps1[:, 2] > 0)
        kps[:, 2] = np.where(both, np.minimum(kps0[:, 2], kps1[:, 2]), 0.0)
        kps[~both, :2] = 0.0
        return box0 * (1 - w) + box1 * w, math.nan, kps
