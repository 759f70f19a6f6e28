"""The people of every analysed frame, gathered one frame at a time in bounded memory.

The self-calibration needs each person's observations in time order, linked into tracks, and no
more of them than the fit uses (:data:`mtvideo.calibration.selfcal.MAX_FIT_OBSERVATIONS`, after
:func:`~mtvideo.calibration.observations.thin`). :class:`ObservationStream` takes the frames as
the pipeline decodes them: each person becomes a few axis points, the tracks are linked as the
frames arrive, and once more than :data:`MAX_STORED` observations are held, every track keeps
only every other run of :data:`RUN` consecutive observations (the rule ``thin`` applies at the
end), so an hour of video holds no more than a minute of it, and every person is kept.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.optimize import linear_sum_assignment

from mtvideo.calibration.observations import (
    ANKLES,
    HEAD,
    MIN_CONFIDENCE,
    NOISE_FLOOR_PX,
    SPAN_RATIO,
    Observations,
    parts_of,
)
from mtvideo.pose.types import Person

#: Observations held before the stream thins itself (a few times what the fit uses, so that the
#: final thinning still chooses evenly along every track).
MAX_STORED = 4000
#: Consecutive observations kept together (``thin``'s runs: each keeps its neighbours for the
#: walking direction).
RUN = 3
#: Longest gap (s) over which a track is continued, and the walker's gate: a foot may move
#: ``GATE_SLACK + GATE_PER_S · dt`` statures between two observations of one person.
MAX_GAP_S = 2.5
GATE_SLACK = 0.5
GATE_PER_S = 1.0

_FIELDS = ("uv", "sigma", "ratio", "mask", "frame", "time_s", "track", "size_px", "rank")


def stream_of(frames: Iterable[tuple[float, list[Person]]]) -> ObservationStream:
    """A stream fed ``(time_s, people)`` frames, in time order."""
    stream = ObservationStream()
    for time_s, people in frames:
        stream.add(time_s, people)
    return stream


def extract(frames: Iterable[tuple[float, list[Person]]]) -> Observations:
    """Observations of every usable person of ``(time_s, people)`` frames, linked into tracks."""
    return stream_of(frames).observations()


class ObservationStream:
    """Upright-person observations of a video's analysed frames, fed with :meth:`add`."""

    def __init__(
        self,
        min_confidence: float = MIN_CONFIDENCE,
        min_size_px: float = 20.0,
        max_stored: int = MAX_STORED,
    ) -> None:
        self.min_confidence = min_confidence
        self.min_size_px = min_size_px
        self.max_stored = max_stored
        self.n_frames = 0
        self.stride = 1  # every ``stride``-th run of each track is held
        self._chunks: list[dict[str, np.ndarray]] = []
        self._held = 0
        # per track: its latest foot point, pixel size, time, and observations seen so far
        self._last_foot: list[np.ndarray] = []
        self._last_size: list[float] = []
        self._last_time: list[float] = []
        self._seen: list[int] = []
        self._live: list[int] = []  # tracks still within MAX_GAP_S, in order of creation

    def add(self, time_s: float, people: list[Person]) -> None:
        """The people of the next analysed frame (frames in time order)."""
        frame = self.n_frames
        self.n_frames += 1
        if not people:
            return
        kps = np.stack([np.asarray(p.keypoints, np.float64).reshape(17, 3) for p in people])
        uv, rel, ratio, mask, usable = parts_of(kps, self.min_confidence)
        size = np.linalg.norm(uv[:, ANKLES] - uv[:, HEAD], axis=-1)
        keep = usable & (size >= self.min_size_px)
        if not keep.any():
            return
        uv, size = uv[keep], size[keep]
        sigma = rel[keep] * (size / SPAN_RATIO)[:, None] + NOISE_FLOOR_PX
        track = self._link(uv[:, ANKLES], size, float(time_s))
        rank = np.array([self._seen[t] for t in track], np.int64)
        for t in track:
            self._seen[t] += 1
        n = len(track)
        chunk = {
            "uv": uv, "sigma": sigma, "ratio": ratio[keep], "mask": mask[keep],
            "frame": np.full(n, frame, np.int64), "time_s": np.full(n, float(time_s)),
            "track": track, "size_px": size, "rank": rank,
        }  # fmt: skip
        held = (rank // RUN) % self.stride == 0
        if not held.all():
            chunk = {k: v[held] for k, v in chunk.items()}
        self._chunks.append(chunk)
        self._held += int(held.sum())
        while self._held > self.max_stored and self._halve():
            pass

    def observations(self) -> Observations:
        """All held observations, tracks numbered 0.. in order of appearance."""
        if not self._chunks:
            return Observations(
                np.zeros((0, 4, 2)), np.zeros((0, 4)), np.zeros((0, 4)), np.zeros((0, 4), bool),
                np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64), np.zeros(0),
            )  # fmt: skip
        a = self._merged()
        return Observations(*(a[k] for k in _FIELDS[:-1])).subset(np.arange(len(a["track"])))

    def _merged(self) -> dict[str, np.ndarray]:
        if len(self._chunks) > 1:
            self._chunks = [{k: np.concatenate([c[k] for c in self._chunks]) for k in _FIELDS}]
        return self._chunks[0]

    def _halve(self) -> bool:
        """Hold every other run of every track; False when that frees nothing (every track
        already down to one run: memory then grows with the number of people alone)."""
        a = self._merged()
        keep = (a["rank"] // RUN) % (2 * self.stride) == 0
        if keep.all():
            return False
        self.stride *= 2
        self._chunks = [{k: v[keep] for k, v in a.items()}]
        self._held = int(keep.sum())
        return True

    def _link(self, foot: np.ndarray, size: np.ndarray, t: float) -> np.ndarray:
        """Track ids of one frame's observations: a one-to-one nearest-foot assignment to the
        tracks seen within :data:`MAX_GAP_S`, gated by how far a walker gets in the time
        between; the rest start tracks of their own."""
        self._live = [k for k in self._live if t - self._last_time[k] <= MAX_GAP_S]
        track = -np.ones(len(foot), np.int64)
        live = [k for k in self._live if t - self._last_time[k] > 0]
        if live:
            prev_foot = np.array([self._last_foot[k] for k in live])
            prev_size = np.array([self._last_size[k] for k in live])
            dt = t - np.array([self._last_time[k] for k in live])
            scale = 0.5 * (prev_size[:, None] + size[None, :]) / SPAN_RATIO
            dist = np.linalg.norm(prev_foot[:, None] - foot[None, :], axis=-1) / scale
            cost = np.where(dist < GATE_SLACK + GATE_PER_S * dt[:, None], dist, 1e6)
            for r, c in zip(*linear_sum_assignment(cost), strict=True):
                if cost[r, c] < 1e6:
                    track[c] = live[r]
        for c in range(len(foot)):
            if track[c] < 0:
                track[c] = len(self._seen)
                self._seen.append(0)
                self._last_foot.append(foot[c])
                self._last_size.append(0.0)
                self._last_time.append(t)
                self._live.append(int(track[c]))
            k = int(track[c])
            self._last_foot[k], self._last_size[k], self._last_time[k] = foot[c], size[c], t
        return track
