"""One tracked person: its Kalman filter, recent observations, counters and appearance."""

from __future__ import annotations

import numpy as np

from mtvideo.tracking.boxes import box_to_z, direction, z_to_box
from mtvideo.tracking.kalman import BoxKalmanFilter


class Track:
    """State of one track, following OC-SORT's ``KalmanBoxTracker``.

    Observations are kept by *age* (number of predictions so far), as officially, but with an
    explicit "has an observation" state instead of a ``[-1, -1, -1, -1, -1]`` placeholder whose
    sign of the sum was tested (that test misfires for boxes at the top-left image border). Each
    stored box is its own array, so a camera-motion warp moves each box exactly once.
    """

    def __init__(
        self,
        box: np.ndarray,
        det_index: int,
        uid: int,
        delta_t: int,
        embedding: np.ndarray | None = None,
        oru: bool = True,
    ) -> None:
        self.kf = BoxKalmanFilter(box, oru)
        self.uid = uid  # internal, in creation order
        self.public_id: int | None = None  # given when first output
        self.delta_t = delta_t
        self.age = 0
        self.hits = 0
        self.hit_streak = 0
        self.time_since_update = 0
        self.observations: dict[int, np.ndarray] = {}
        self.last_age: int | None = None
        self.velocity: np.ndarray | None = None  # unit (dy, dx)
        self.embedding = embedding
        self.det_index = det_index  # index of the detection of the latest match (or birth)
        self.score = 0.0

    @property
    def last_observation(self) -> np.ndarray | None:
        """The latest matched box (4,), or None for a track not matched since birth."""
        return None if self.last_age is None else self.observations[self.last_age]

    def predict(self) -> np.ndarray:
        """Advance one frame; returns the predicted box (4,)."""
        self.kf.predict(clamp_area=True)
        self.age += 1
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        return z_to_box(self.kf.x)

    def previous_observation(self) -> np.ndarray | None:
        """The box OCM measures the direction from: ``delta_t`` frames back, else the nearest
        later one within that window, else the latest observation (official ``k_previous_obs``).
        """
        for dt in range(self.delta_t, 0, -1):
            box = self.observations.get(self.age - dt)
            if box is not None:
                return box
        return self.last_observation

    def update(self, box: np.ndarray, score: float, det_index: int) -> None:
        """Match with detection ``box`` (4,) of this frame."""
        box = np.array(box, dtype=np.float64).reshape(4)
        if self.last_age is not None:
            previous = None
            for dt in range(self.delta_t, 0, -1):
                previous = self.observations.get(self.age - dt)
                if previous is not None:
                    break
            if previous is None:
                previous = self.last_observation
            self.velocity = direction(previous, box)
        self.observations[self.age] = box
        self.last_age = self.age
        oldest = self.age - self.delta_t
        for key in [k for k in self.observations if k < oldest]:
            del self.observations[key]
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1
        self.det_index = det_index
        self.score = float(score)
        self.kf.update(box_to_z(box))

    def mark_missed(self) -> None:
        """No detection this frame."""
        self.kf.update(None)

    def update_embedding(self, embedding: np.ndarray, alpha: float) -> None:
        """Dynamic appearance: ``e = α e + (1 − α) d``, renormalised."""
        if self.embedding is None:
            self.embedding = embedding.copy()
            return
        e = alpha * self.embedding + (1.0 - alpha) * embedding
        norm = np.linalg.norm(e)
        self.embedding = e / norm if norm > 0 else e

    def state_box(self) -> np.ndarray:
        """The Kalman filter's current box (4,)."""
        return z_to_box(self.kf.x)

    def warp(self, affine: np.ndarray) -> None:
        """Apply a 2×3 image affine (previous frame → this frame) to everything stored."""
        m = affine[:, :2]
        t = affine[:, 2]
        for key, box in self.observations.items():
            corners = box.reshape(2, 2) @ m.T + t
            self.observations[key] = corners.reshape(4)
        self.kf.warp(m, t)
