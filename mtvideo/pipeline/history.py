"""Per-track keypoint history and its resampling to the model's 2 Hz steps.

The tracker runs at the video's frame rate; MonoTransmotion looks at 4 steps 0.5 s apart ending at
the current frame. Each track keeps its recent keypoints (bounded: only what the last window can
use), and :meth:`TrackHistory.window` samples the steps ``t − 0.5·k`` for k = 3, 2, 1, 0.
A step takes the observation nearest in time when one lies within half a frame period, otherwise
it interpolates linearly between the observations around it if they are at most ``max_gap_s``
apart; else the step is missing and the window only reaches back to the step after it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

STEP_S = 0.5  # the model's 2 Hz
OBS_STEPS = 4


@dataclass
class _Track:
    times: deque
    keypoints: deque
    last_seen: float


class TrackHistory:
    """Recent keypoints of every track, sampled into model windows.

    Args:
        fps: the video's frame rate (sets the nearest-frame tolerance).
        max_gap_s: the longest gap between two observations that is bridged by interpolation.
        forget_after_s: tracks not seen for this long are dropped.
        steps: steps per window (the model's observed length).
        step_s: time between steps (the model's time base).

    Any (K, 3) rows of x, y, confidence can be kept, e.g. (1, 3) ground positions.
    """

    def __init__(
        self,
        fps: float,
        max_gap_s: float = 0.75,
        forget_after_s: float = 5.0,
        steps: int = OBS_STEPS,
        step_s: float = STEP_S,
    ) -> None:
        self.fps = float(fps)
        self.tolerance_s = 0.5 / self.fps + 1e-6
        self.max_gap_s = max_gap_s
        self.forget_after_s = forget_after_s
        self.steps = steps
        self.step_s = step_s
        self.horizon_s = step_s * (steps - 1) + max_gap_s + 1.0 / self.fps
        self._tracks: dict[int, _Track] = {}

    def __len__(self) -> int:
        return len(self._tracks)

    def add(self, track_id: int, time_s: float, keypoints: np.ndarray) -> None:
        """Record a track's (17, 3) keypoints at ``time_s`` (times must not go backwards)."""
        trk = self._tracks.get(track_id)
        if trk is None:
            trk = self._tracks[track_id] = _Track(deque(), deque(), time_s)
        trk.times.append(float(time_s))
        trk.keypoints.append(np.asarray(keypoints, dtype=np.float32))
        trk.last_seen = float(time_s)
        while trk.times and trk.times[0] < time_s - self.horizon_s:
            trk.times.popleft()
            trk.keypoints.popleft()

    def forget_stale(self, now_s: float) -> None:
        """Drop tracks unseen for ``forget_after_s`` (bounds memory on long videos)."""
        limit = self.forget_after_s
        stale = [tid for tid, t in self._tracks.items() if now_s - t.last_seen > limit]
        for tid in stale:
            del self._tracks[tid]

    def window(self, track_id: int, now_s: float) -> tuple[np.ndarray, int]:
        """(steps, 17, 3) keypoints of the steps ending at ``now_s`` and how many are valid.

        The valid steps come first, oldest first, the current step last (``n`` of them); the
        remaining rows are zero. This is the layout the causal localizer takes with ``lengths``.
        """
        trk = self._tracks.get(track_id)
        if trk is None:
            return np.zeros((self.steps, 17, 3), np.float32), 0
        out = np.zeros((self.steps, *trk.keypoints[-1].shape), np.float32)
        times = np.fromiter(trk.times, dtype=np.float64, count=len(trk.times))
        steps: list[np.ndarray] = []
        for k in range(self.steps):
            sample = self._sample(times, trk.keypoints, now_s - self.step_s * k)
            if sample is None:
                break
            steps.append(sample)
        n = len(steps)
        for i, kps in enumerate(reversed(steps)):
            out[i] = kps
        return out, n

    def _sample(self, times: np.ndarray, kps: deque, t: float) -> np.ndarray | None:
        if times.size == 0:
            return None
        j = int(np.searchsorted(times, t))
        best = None
        for cand in (j - 1, j):
            if 0 <= cand < times.size and (
                best is None or abs(times[cand] - t) < abs(times[best] - t)
            ):
                best = cand
        if best is not None and abs(times[best] - t) <= self.tolerance_s:
            return kps[best]
        if 0 < j < times.size:
            t0, t1 = times[j - 1], times[j]
            if t1 - t0 <= self.max_gap_s:
                w = (t - t0) / (t1 - t0)
                a, b = kps[j - 1], kps[j]
                both = (a[:, 2] > 0) & (b[:, 2] > 0)
                mixed = a * (1 - w) + b * w
                mixed[:, 2] = np.where(both, np.minimum(a[:, 2], b[:, 2]), 0.0)
                mixed[~both, :2] = 0.0
                return mixed
        return None
