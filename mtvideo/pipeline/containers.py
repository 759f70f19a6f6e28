"""The trajectory stage's output container: one frame's tracks, localized and predicted.

``Frame`` (:mod:`mtvideo.video`) → people (:mod:`mtvideo.pose`) → ``Tracks``
(:mod:`mtvideo.tracking`) → :class:`Trajectories`, which every sink reads. It owns the column
layout of the per-frame tables (:meth:`Trajectories.columns`), so a table sink never needs to know
how the numbers were made.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from mtvideo.outputs import schema
from mtvideo.pose.types import N_KEYPOINTS


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Per-track quantities of one frame, as parallel arrays over its M tracks.

    Attributes:
        frame_index, time_s: the frame.
        track_ids (M,), boxes (M, 4) pixels, scores (M,), keypoints_px (M, 17, 3) as detected.
        bev (M, 2): ground position, world metres. distance_m, sigma_m (M,): camera → person
            distance and its Laplace scale b. speed_mps, heading_deg (M,): from the last two steps.
        n_obs (M,): model steps observed. predicted (M,): 1 where ``pred`` is filled.
        pred (M, P, 2): predicted ground positions 0.5·k s ahead. closest_m, closest_s (M,):
            smallest predicted distance to the camera and when.
    """

    frame_index: int
    time_s: float
    track_ids: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    keypoints_px: np.ndarray
    bev: np.ndarray
    distance_m: np.ndarray
    sigma_m: np.ndarray
    speed_mps: np.ndarray
    heading_deg: np.ndarray
    n_obs: np.ndarray
    predicted: np.ndarray
    pred: np.ndarray
    closest_m: np.ndarray
    closest_s: np.ndarray

    def __post_init__(self) -> None:
        m = len(self.track_ids)
        shapes = {
            "boxes": (m, 4),
            "keypoints_px": (m, N_KEYPOINTS, 3),
            "bev": (m, 2),
            "pred": (m, self.pred.shape[1] if self.pred.ndim == 3 else -1, 2),
        }
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, np.ndarray):
                continue
            want = shapes.get(f.name, (m,))
            if value.shape != want:
                raise ValueError(f"Trajectories.{f.name} has shape {value.shape}, want {want}")

    def __len__(self) -> int:
        return len(self.track_ids)

    @classmethod
    def empty(cls, frame_index: int, time_s: float, pred_steps: int) -> Trajectories:
        """A frame in which nobody is tracked."""
        z = np.zeros(0)
        zi = np.zeros(0, np.int64)
        return cls(
            frame_index,
            time_s,
            zi,
            np.zeros((0, 4)),
            z,
            np.zeros((0, N_KEYPOINTS, 3)),
            np.zeros((0, 2)),
            z,
            z,
            z,
            z,
            zi,
            zi,
            np.zeros((0, pred_steps, 2)),
            z,
            z,
        )

    def columns(self, keypoints: bool) -> dict[str, np.ndarray]:
        """The table columns of :mod:`mtvideo.outputs.schema`, with the keypoints if asked."""
        m = len(self)
        cols: dict[str, np.ndarray] = {
            "frame": np.full(m, self.frame_index, np.int64),
            "time_s": np.full(m, self.time_s),
            "track_id": self.track_ids,
            "x1": self.boxes[:, 0],
            "y1": self.boxes[:, 1],
            "x2": self.boxes[:, 2],
            "y2": self.boxes[:, 3],
            "score": self.scores,
            "bev_x_m": self.bev[:, 0],
            "bev_y_m": self.bev[:, 1],
            "distance_m": self.distance_m,
            "loc_sigma_m": self.sigma_m,
            "speed_mps": self.speed_mps,
            "heading_deg": self.heading_deg,
            "n_obs": self.n_obs,
            "predicted": self.predicted,
            "closest_pred_m": self.closest_m,
            "closest_pred_s": self.closest_s,
        }
        for k in range(self.pred.shape[1]):
            cols[f"pred{k + 1}_x_m"] = self.pred[:, k, 0]
            cols[f"pred{k + 1}_y_m"] = self.pred[:, k, 1]
        if keypoints:
            flat = self.keypoints_px.reshape(m, len(schema.KEYPOINT_COLUMNS))
            for j, (name, _) in enumerate(schema.KEYPOINT_COLUMNS):
                cols[name] = flat[:, j]
        return cols
