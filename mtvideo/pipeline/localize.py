"""The trajectory stage: place every track of a frame on the ground in BEV and predict its path.

1. The localizer sees each track's last keypoint steps at 2 Hz (:mod:`mtvideo.pipeline.history`),
   causally and batched across the frame's tracks, and gives a 3D position with a Laplace scale b.
2. With a known camera pose (a calibration file or a self-calibration), the feet fix the ground
   position directly wherever they are seen (:func:`~mtvideo.pipeline.fusion.ground_position`).
   Under a measured camera both are fused by their uncertainties; under an estimated one (the
   self-calibration, or a file ``mtvideo calibrate`` wrote) the feet alone place everyone whose
   feet are seen, as the network's distances run long there. Without a pose, the network's
   position is used as is.
   Where the feet are not seen, the network's distance is first blended with a one-factor
   height prior read from every keypoint kept (:func:`height_prior_distance`): on real
   OpenPifpaf people without their legs the network alone is far off (KITTI, docs/provenance.md).
3. Each track's ground positions are kept and sampled at 2 Hz; the last 4 of them feed the
   predictor and give speed and heading. Everything uses only the past (the row's own frame
   included), as a live system would.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mtvideo.camera import SPREAD_KEYS, Camera
from mtvideo.model.predictor import SIGMA_PER_B
from mtvideo.pipeline.fusion import (
    DEFAULT_FEET,
    FeetModel,
    ankle_midpoint,
    fuse_ground,
    ground_position,
    scale_camera_share,
)
from mtvideo.pipeline.history import TrackHistory

#: the body height taken where the model's box height is unknown (m), for the distance to the
#: body centre
FALLBACK_BODY_HEIGHT_M = 1.72

# -- where the feet are not seen: the network's distance blended with a height prior ------------

#: height of each COCO keypoint above the ground, in statures: the simulator's means over walking
#: and standing adults (``benchmarks/calibration.py --ratios``); NaN for the arms, which swing
PART_HEIGHTS = np.array([0.903, 0.927, 0.927, 0.916, 0.916, 0.810, 0.810, np.nan, np.nan,
                         np.nan, np.nan, 0.522, 0.522, 0.282, 0.282, 0.057, 0.057])  # fmt: skip
#: the stature the height prior assumes (m)
PRIOR_STATURE_M = 1.7
#: least span of the keypoints the prior reads (statures), e.g. the head and the hips
MIN_PRIOR_SPAN = 0.25


def height_prior_distance(keypoints: np.ndarray, fy: float, factor: float) -> np.ndarray:
    """(N,) distance from each person's pixel scale: the slope of the keypoints' image rows
    against their heights in :data:`PART_HEIGHTS` (least squares over every keypoint seen,
    so any part of the body serves, a crop included) gives pixels per stature ``p``, and
    ``r = factor · fy · PRIOR_STATURE_M / p``; NaN where the keypoints span less than
    :data:`MIN_PRIOR_SPAN` or point the wrong way."""
    kps = np.asarray(keypoints, dtype=np.float64).reshape(-1, 17, 3)
    use = (kps[..., 2] > 0) & np.isfinite(PART_HEIGHTS)
    z = np.where(use, PART_HEIGHTS, 0.0)
    v = np.where(use, kps[..., 1], 0.0)
    n = np.maximum(use.sum(axis=1), 1)
    dz = np.where(use, z - (z.sum(axis=1) / n)[:, None], 0.0)
    dv = np.where(use, v - (v.sum(axis=1) / n)[:, None], 0.0)
    var = np.square(dz).sum(axis=1)
    with np.errstate(all="ignore"):
        per_stature = -(dz * dv).sum(axis=1) / var
        span = np.where(use, z, -np.inf).max(axis=1) - np.where(use, z, np.inf).min(axis=1)
        r = factor * fy * PRIOR_STATURE_M / per_stature
    return np.where((span >= MIN_PRIOR_SPAN) & (per_stature > 0), r, np.nan)


def feet_seen(
    keypoints: np.ndarray, boxes: np.ndarray, image_height: int | None, feet: FeetModel
) -> np.ndarray:
    """(N,) whether the feet are seen: an ankle at ``MIN_ANKLE_CONF`` and the box clear of the
    lower image edge (the test of :func:`~mtvideo.pipeline.fusion.ground_position`)."""
    _, seen = ankle_midpoint(np.asarray(keypoints, dtype=np.float64).reshape(-1, 17, 3))
    if image_height is not None:
        seen &= np.asarray(boxes, dtype=np.float64)[:, 3] < image_height - feet.box_edge_margin_px
    return seen


def feetless_distance(
    r_net: np.ndarray, r_prior: np.ndarray, seen: np.ndarray, feet: FeetModel
) -> np.ndarray:
    """The distance of each person: the network's where the feet are seen, else its blend
    ``w · r_net + (1 − w) · r_prior`` with the height prior (``feet.feetless_net_weight``)."""
    w = feet.feetless_net_weight
    blend = ~np.asarray(seen, bool) & np.isfinite(r_prior) & np.isfinite(r_net)
    return np.where(blend, w * r_net + (1.0 - w) * np.where(blend, r_prior, 0.0), r_net)


class GroundHistory:
    """Each track's ground positions and their noise (σ per axis, metres) over time, sampled at
    the model's 2 Hz steps."""

    def __init__(
        self, fps: float, max_gap_s: float, forget_after_s: float, steps: int, step_s: float
    ) -> None:
        self._h = TrackHistory(fps, max_gap_s, forget_after_s, steps, step_s)

    def add(
        self, ids: np.ndarray, time_s: float, xy: np.ndarray, sigma: np.ndarray | None = None
    ) -> None:
        s = np.zeros(len(ids)) if sigma is None else np.nan_to_num(sigma, nan=0.0)
        for tid, p, si in zip(ids, xy, s, strict=True):
            if np.isfinite(p).all():
                rows = [[p[0], p[1], 1.0], [si, 0.0, 1.0]]
            else:
                rows = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
            self._h.add(int(tid), time_s, np.array(rows))

    def steps(self, ids: np.ndarray, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, T, 2) positions of the last T steps ending at ``time_s`` (oldest first, NaN
        before the run of known steps that ends now), (M, T) their σ, and the run's length."""
        T = self._h.steps
        out = np.full((len(ids), T, 2), np.nan)
        sigma = np.full((len(ids), T), np.nan)
        counts = np.zeros(len(ids), np.int64)
        for i, tid in enumerate(ids):
            win, n = self._h.window(int(tid), time_s)
            known = win[:n, 0, 2] > 0
            run = n - int(np.flatnonzero(~known)[-1]) - 1 if not known.all() else n
            if run:
                out[i, T - run :] = win[n - run : n, 0, :2]
                sigma[i, T - run :] = win[n - run : n, 1, 0]
            counts[i] = run
        return out, sigma, counts

    def forget_stale(self, now_s: float) -> None:
        self._h.forget_stale(now_s)


def rule_predictor(kind: str, mt: Any) -> Callable[[np.ndarray], np.ndarray]:
    """Constant velocity or the Kalman baseline (:mod:`mtvideo.model.baselines`) with the model's
    time base: world positions (N, obs, 2) → (N, pred, 2)."""
    import torch

    from mtvideo.model.baselines import ConstantVelocity, KalmanPredictor, RuleConfig

    config = RuleConfig(obs_len=int(mt.obs_len), pred_len=int(mt.pred_len), dt=float(mt.step_s))
    module = {"cv": ConstantVelocity, "kalman": KalmanPredictor}[kind](config)

    def predict(obs: np.ndarray) -> np.ndarray:
        t = torch.as_tensor(np.asarray(obs, np.float64))
        anchor = t[:, -1:]
        with torch.no_grad():
            return (module(t - anchor) + anchor).numpy()

    return predict


class TrajectoryStage:
    """Windows of keypoints → ground positions, uncertainties, motion and predictions.

    Args:
        mt: the MonoTransmotion model (``localize`` and ``predict``).
        camera: intrinsics for the model; pose for world coordinates and the ground geometry;
            an estimated camera's spread (``extra``, :data:`~mtvideo.camera.SPREAD_KEYS`)
            widens the feet's and the network's positions before they are fused.
        ground_fusion: use the feet's ground position (only with a known camera pose).
        positions: the tracks' ground-position history.
    """

    def __init__(
        self,
        mt: Any,
        camera: Camera,
        ground_fusion: bool,
        positions: GroundHistory,
        feet: FeetModel = DEFAULT_FEET,
        predictor: str = "mt",
    ) -> None:
        self.mt = mt
        self.camera = camera
        self.fuse = ground_fusion and camera.pose_known
        self.K = camera.K.astype(np.float32)
        self.obs_steps = int(mt.obs_len)
        self.pred_steps = int(mt.pred_len)
        self.step_s = float(mt.step_s)
        self.positions = positions
        spread = {k: float(camera.extra.get(k, 0.0)) for k in SPREAD_KEYS}
        self.pose_std_deg = spread["pose_std_deg"]
        self.focal_rel_std = spread["focal_rel_std"]
        self.height_rel_std = spread["height_rel_std"]
        # an estimated camera carries its spread (self-calibration, or a calibrate-written file)
        self.estimated = any(v > 0 for v in spread.values())
        self.feet = feet
        if predictor == "mt":
            self.predict = mt.predict
        else:
            rule = rule_predictor(predictor, mt)
            self.predict = lambda obs, sigma=None: rule(obs)

    def __call__(
        self,
        ids: np.ndarray,
        time_s: float,
        windows: np.ndarray,
        lengths: np.ndarray,
        boxes: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """windows (M, T, 17, 3) undistorted keypoints ending at this frame, lengths (M,),
        boxes (M, 4) of this frame → per-track arrays of :class:`Trajectories`."""
        bev, b, b_noise, distance = self._place(windows, lengths, boxes)
        # the predictor sees the positions' own noise: an estimated camera's error is one error
        # shared by the whole scene, not jitter along a track
        self.positions.add(ids, time_s, bev, SIGMA_PER_B * b_noise)
        steps, sigma, n = self.positions.steps(ids, time_s)
        speed, heading = self._motion(steps, n)
        pred, closest_m, closest_s = self._predict(steps, sigma, n)
        return {
            "bev": bev,
            "distance_m": distance,
            "sigma_m": b,
            "speed_mps": speed,
            "heading_deg": heading,
            "n_obs": n,
            "predicted": (n >= self.obs_steps).astype(np.int64),
            "pred": pred,
            "closest_m": closest_m,
            "closest_s": closest_s,
        }

    def _place(
        self, windows, lengths, boxes
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Ground position, its Laplace b (the camera's share scaled by
        ``feet.camera_share_scale``), the b without the camera's own spread, and the distance to
        the body centre, this frame."""
        loc = self.mt.localize(windows, self.K, lengths)
        idx, last = np.arange(len(lengths)), lengths - 1
        xyz = loc.xyz_cam.astype(np.float64)[idx, last]  # (M, 3)
        r = loc.distance_m.astype(np.float64)[idx, last]
        b = loc.sigma_m.astype(np.float64)[idx, last]
        current = windows[idx, last]
        xyz, r, b = self._feetless(current, boxes, xyz, r, b)
        world = self.camera.cam_to_world(xyz)
        if not self.fuse:
            return world[:, :2], b, b, r
        geo, geo_b, usable = ground_position(
            self.camera, current, boxes, self.pose_std_deg, self.feet, self.height_rel_std
        )
        feet_first = self.estimated and not self.feet.net_with_estimated_camera
        net_xy, net_b = world[:, :2], b
        xy, b = fuse_ground(
            geo,
            geo_b,
            usable,
            net_xy,
            net_b,
            self.feet.net_b_scale,
            self.focal_rel_std,
            self.camera.center_world[:2],
            feet_first=feet_first,
        )
        b_noise = b
        if self.estimated:
            _, geo_b0, _ = ground_position(self.camera, current, boxes, 0.0, self.feet, 0.0)
            _, b_noise = fuse_ground(
                geo, geo_b0, usable, net_xy, net_b, self.feet.net_b_scale, feet_first=feet_first
            )
            # only the reported b: the fusion above weighed the positions with the whole spread
            b = scale_camera_share(b, b_noise, self.feet.camera_share_scale)
        height = np.nan_to_num(
            loc.box_size_m[idx, last, 0].astype(np.float64), nan=FALLBACK_BODY_HEIGHT_M
        )
        centre = np.c_[xy, 0.5 * height]
        return xy, b, b_noise, np.linalg.norm(centre - self.camera.center_world, axis=1)

    def _feetless(self, current, boxes, xyz, r, b):
        """Where the feet are not seen, the network's position moved along its ray to the blend
        of its distance with the height prior; b grows to the blend's own relative error."""
        if self.feet.feetless_net_weight >= 1.0 or not len(r):
            return xyz, r, b
        size = self.camera.image_size
        seen = feet_seen(current, boxes, None if size is None else size[1], self.feet)
        prior = height_prior_distance(current, float(self.K[1, 1]), self.feet.prior_factor)
        r_new = feetless_distance(r, prior, seen, self.feet)
        moved = r_new != r
        if not moved.any():
            return xyz, r, b
        xyz = xyz.copy()
        xyz[moved] *= (r_new[moved] / np.maximum(r[moved], 1e-6))[:, None]
        b = np.where(moved, np.maximum(b, self.feet.feetless_b_rel * r_new), b)
        return xyz, r_new, b

    def _motion(self, steps: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = len(n)
        speed = np.full(m, np.nan)
        heading = np.full(m, np.nan)
        two = n >= 2
        if two.any():
            v = (steps[two, -1] - steps[two, -2]) / self.step_s
            speed[two] = np.linalg.norm(v, axis=1)
            heading[two] = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
        return speed, heading

    def _predict(self, steps, sigma, n) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = len(n)
        pred = np.full((m, self.pred_steps, 2), np.nan)
        closest_m = np.full(m, np.nan)
        closest_s = np.full(m, np.nan)
        full = n >= self.obs_steps
        if not full.any():
            return pred, closest_m, closest_s
        obs = steps[full][:, -self.obs_steps :].astype(np.float32)
        pred[full] = self.predict(obs, sigma[full][:, -self.obs_steps :].astype(np.float32))
        gap = np.linalg.norm(pred[full] - self.camera.center_world[:2], axis=-1)  # (F, P)
        k = np.nanargmin(np.where(np.isfinite(gap), gap, np.inf), axis=1)
        closest_m[full] = gap[np.arange(len(k)), k]
        closest_s[full] = (k + 1) * self.step_s
        return pred, closest_m, closest_s
