"""Head-to-foot observations of people, taken from their pose keypoints.

A detected person gives up to four points on their body axis: the head (the mean of the found
face keypoints), the mid-shoulders, the mid-hips and the mid-ankles. Each lies at a known fraction
of the person's stature above their ground point (:data:`PART_RATIOS`); those fractions and their
spread were measured on the simulator's walking bodies (:mod:`mtvideo.synth`, see
``benchmarks/calibration.py --ratios``), not on any real clip. The head top is not a COCO
keypoint, so stature enters only through these ratios.

Observations are linked into tracks as the frames arrive
(:mod:`mtvideo.calibration.observation_stream`), so that the bootstrap can resample people (not
frames) and a person who never moves counts once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.pose.types import Keypoint as K

#: Height above the ground of each COCO keypoint used, as a fraction of stature (simulator means
#: over walking and standing adults; the ankles' is the mean of the planted and the swinging foot).
KEYPOINT_RATIOS: dict[int, float] = {
    K.NOSE: 0.903,
    K.LEFT_EYE: 0.927, K.RIGHT_EYE: 0.927,
    K.LEFT_EAR: 0.916, K.RIGHT_EAR: 0.916,
    K.LEFT_SHOULDER: 0.810, K.RIGHT_SHOULDER: 0.810,
    K.LEFT_HIP: 0.522, K.RIGHT_HIP: 0.522,
    K.LEFT_ANKLE: 0.0565, K.RIGHT_ANKLE: 0.0565,
}  # fmt: skip
#: The parts of the body axis: keypoints, and the 3D spread of the part about the axis point at
#: its ratio height, in statures (height jitter plus the sideways and forward offsets of the
#: keypoints while walking) when both sides / only one side are found.
PARTS: tuple[tuple[str, tuple[int, ...], float, float], ...] = (
    ("head", (K.NOSE, K.LEFT_EYE, K.RIGHT_EYE, K.LEFT_EAR, K.RIGHT_EAR), 0.025, 0.04),
    ("shoulders", (K.LEFT_SHOULDER, K.RIGHT_SHOULDER), 0.02, 0.08),
    ("hips", (K.LEFT_HIP, K.RIGHT_HIP), 0.02, 0.06),
    ("ankles", (K.LEFT_ANKLE, K.RIGHT_ANKLE), 0.04, 0.09),
)
HEAD, SHOULDERS, HIPS, ANKLES = range(len(PARTS))
#: Head-to-ankle span as a fraction of stature (for pixel sizes).
SPAN_RATIO = float(np.mean([KEYPOINT_RATIOS[k] for k in (1, 3)]) - KEYPOINT_RATIOS[15])
#: Keypoints below this confidence are not used.
MIN_CONFIDENCE = 0.3
#: Detector noise floor (pixels) added to every part's spread.
NOISE_FLOOR_PX = 1.0


@dataclass(frozen=True)
class Observations:
    """N upright-person observations in parallel arrays (P = len(PARTS) parts).

    Attributes:
        uv: (N, P, 2) pixel position of each part (undefined where ``mask`` is False).
        sigma: (N, P) expected pixel spread of each part.
        ratio: (N, P) height of each part above the ground, in statures.
        mask: (N, P) part found.
        frame: (N,) index of the analysed frame the observation comes from.
        time_s: (N,) time of that frame.
        track: (N,) person (track) id, 0..n_tracks-1.
        size_px: (N,) head-to-ankle length in pixels.
    """

    uv: np.ndarray
    sigma: np.ndarray
    ratio: np.ndarray
    mask: np.ndarray
    frame: np.ndarray
    time_s: np.ndarray
    track: np.ndarray
    size_px: np.ndarray

    def __len__(self) -> int:
        return len(self.frame)

    @property
    def n_tracks(self) -> int:
        return int(self.track.max()) + 1 if len(self) else 0

    @property
    def head(self) -> np.ndarray:
        return self.uv[:, HEAD]

    @property
    def foot(self) -> np.ndarray:
        return self.uv[:, ANKLES]

    def subset(self, index: np.ndarray) -> Observations:
        """The observations at ``index`` (a mask or integer indices), tracks renumbered."""
        track = self.track[index]
        _, track = np.unique(track, return_inverse=True)
        return Observations(
            uv=self.uv[index],
            sigma=self.sigma[index],
            ratio=self.ratio[index],
            mask=self.mask[index],
            frame=self.frame[index],
            time_s=self.time_s[index],
            track=track.astype(np.int64),
            size_px=self.size_px[index],
        )


def parts_of(
    keypoints: np.ndarray, min_confidence: float = MIN_CONFIDENCE
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Parts of M people at once, from their keypoints (M, 17, 3): uv (M, P, 2), relative
    spread (M, P), ratio (M, P), mask (M, P) and usable (M,): head and ankles found, the head
    above the ankles. Vectorised, so that every frame of a long clip costs little."""
    kps = np.asarray(keypoints, dtype=np.float64).reshape(-1, 17, 3)
    m, n = len(kps), len(PARTS)
    conf = np.where(kps[..., 2] >= min_confidence, kps[..., 2], 0.0)
    uv, rel, ratio = np.zeros((m, n, 2)), np.ones((m, n)), np.zeros((m, n))
    mask = np.zeros((m, n), bool)
    for p, (_, idx, both, one) in enumerate(PARTS):
        w = conf[:, list(idx)]
        found = w > 0
        total = w.sum(1)
        mask[:, p] = total > 0
        safe = np.where(mask[:, p], total, 1.0)
        uv[:, p] = np.einsum("mk,mkc->mc", w, kps[:, list(idx), :2]) / safe[:, None]
        ratio[:, p] = w @ np.array([KEYPOINT_RATIOS[k] for k in idx]) / safe
        if p == HEAD:  # an eye and an ear
            paired = (found[:, 1] | found[:, 2]) & (found[:, 3] | found[:, 4])
        else:
            paired = found.sum(1) >= 2
        mean_w = total / np.maximum(found.sum(1), 1)
        rel[:, p] = np.where(paired, both, one) / np.sqrt(np.maximum(mean_w, 0.3))
        rel[~mask[:, p], p] = 1.0
        uv[~mask[:, p], p] = 0.0
    usable = mask[:, HEAD] & mask[:, ANKLES] & (uv[:, HEAD, 1] < uv[:, ANKLES, 1])
    return uv, rel, ratio, mask, usable


def person_parts(
    keypoints: np.ndarray, min_confidence: float = MIN_CONFIDENCE
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Parts of one person (uv (P, 2), relative spread (P,), ratio (P,), mask (P,)), or None
    when the head or the ankles are missing or the head is not above the ankles."""
    uv, rel, ratio, mask, usable = parts_of(keypoints, min_confidence)
    return (uv[0], rel[0], ratio[0], mask[0]) if usable[0] else None


def collapse_static(
    obs: Observations, min_motion: float = 0.25, min_span_s: float = 3.0
) -> tuple[Observations, int]:
    """Keep one observation of each track that never moves (seen over at least ``min_span_s``
    seconds, its foot point stays within ``min_motion`` statures): repeated views of a
    standing person, a statue or a poster add no new geometry and must not outweigh the
    walkers. Returns the observations and how many tracks were static."""
    keep = np.ones(len(obs), bool)
    static = 0
    for t in range(obs.n_tracks):
        idx = np.flatnonzero(obs.track == t)
        if len(idx) < 3 or np.ptp(obs.time_s[idx]) < min_span_s:
            continue
        foot = obs.foot[idx]
        scale = np.median(obs.size_px[idx]) / SPAN_RATIO
        spread = np.linalg.norm(foot - np.median(foot, axis=0), axis=-1).max() / scale
        if spread < min_motion:
            static += 1
            mid = idx[np.argmin(np.linalg.norm(foot - np.median(foot, axis=0), axis=-1))]
            keep[idx] = False
            keep[mid] = True
    return obs.subset(keep), static


#: Longest time (s) between the observations of a run that :func:`thin` keeps: the walking
#: offsets were fitted on the simulator's 2 fps crowds, whose speeds are central differences over
#: 1 s (neighbours 0.5 s apart).
RUN_SPACING_S = 0.5


def thin(obs: Observations, max_n: int, run: int = 3) -> Observations:
    """At most about ``max_n`` observations, every person kept: along each track (in time
    order), runs of ``run`` observations taken at an even stride, so that every kept observation
    still has its neighbours for the walking direction. A run's members are as far apart as the
    stride and :data:`RUN_SPACING_S` allow (at a high frame rate consecutive frames repeat one
    stride's pose and noise): with little to drop that is every k-th observation, with much to
    drop runs of nearly consecutive ones. A long clip then costs the fit no more than a short
    one."""
    if len(obs) <= max_n:
        return obs
    order = np.lexsort((obs.time_s, obs.track))
    track = obs.track[order]
    starts = np.r_[0, np.flatnonzero(np.diff(track)) + 1]
    counts = np.diff(np.r_[starts, len(obs)])
    position = np.arange(len(obs)) - np.repeat(starts, counts)  # rank within its track
    stride = int(np.ceil(len(obs) / max_n))
    # each track's spacing of its members: the most observations within RUN_SPACING_S
    dt = np.diff(obs.time_s[order])
    step = np.empty(len(starts), np.int64)
    for k, (a, n) in enumerate(zip(starts, counts, strict=True)):
        gaps = dt[a : a + n - 1]
        typical = float(np.median(gaps)) if len(gaps) else np.inf
        step[k] = max(1, min(stride, int(RUN_SPACING_S / typical + 1e-9) if typical > 0 else 1))
    gap = np.repeat(step, counts)
    period = gap * run * np.ceil(stride / gap).astype(np.int64)
    phase = position % period
    keep = np.zeros(len(obs), bool)
    keep[order] = (phase % gap == 0) & (phase < gap * run)
    return obs.subset(np.flatnonzero(keep))
