"""Metrics: localization ADE in BEV and prediction ADE/FDE, overall and by distance bin.

* Localization: the causal estimate of every detected frame with a known true position is turned
  into world XY with that frame's camera pose; the error is the BEV distance to the truth,
  averaged over frames (``loc_ade``). ``dist_err`` is the mean |r_hat - r| (MonoLoco's ALE).
  ``heading_err`` (degrees) is the mean angle between the estimated and the true BEV step
  (t-1 -> t) over consecutive scored frames where the person moved at least 0.1 m: what the
  directional loss is about, and what a predictor reads from the observed track.
* Prediction (sequences with at least obs + pred steps and every observed step detected): the
  localizer sees the observed steps only (a noise-aware predictor is told each step's noise
  σ = √(ln 2 / 2)·b, as in the pipeline); the predictor's output is compared with the true
  future world XY. The error is absolute (the anchor is the estimated last observed position,
  so the localization error counts): ADE over the future steps, FDE at the last one.
* ``dist_rel_err`` is the mean |r_hat - r| / r in percent; ``dist_coverage`` the share of frames
  with |r_hat - r| <= ln 2 · b, b the localizer's Laplace scale (``sigma_m``): 0.5 when b is honest.
* Keypoint rule: with ``kp_threshold`` the keypoints under that confidence are zeroed first, as
  ``mtvideo process`` does before localization (``PoseEstimator.model_keypoint_threshold``;
  0.15 for OpenPifpaf).
* Height prior: the pinhole rule r = f_y · 1.7 m / h_px (h_px the vertical extent of the kept
  keypoints), scored as is and with its best single scale factor fitted on the same frames (the
  factor minimising the mean |Δr|: a weighted median), on the same frames as the localizer. With
  a keypoint rule, a second row ("height prior, every keypoint") measures it on every keypoint of
  confidence > 0 (the rule cuts many people to a few joints, which this prior cannot survive).
* Bins by the true camera distance (of the frame for localization, of the last observed step
  for prediction): 0-10, 10-20, 20-30, >30 m.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from mtvideo.model.batches import Prepared, prepare
from mtvideo.model.data import TrajectoryData
from mtvideo.model.geometry import cam_to_world
from mtvideo.model.localizer import decode
from mtvideo.model.predictor import SIGMA_PER_B

BINS = (
    (0.0, 10.0, "0-10 m"),
    (10.0, 20.0, "10-20 m"),
    (20.0, 30.0, "20-30 m"),
    (30.0, np.inf, ">30 m"),
)


@dataclass
class Metrics:
    loc_ade: float = float("nan")
    dist_err: float = float("nan")
    dist_rel_err: float = float("nan")
    dist_coverage: float = float("nan")
    loc_frames: int = 0
    heading_err: float = float("nan")
    heading_steps: int = 0
    pred_ade: float = float("nan")
    pred_fde: float = float("nan")
    pred_sequences: int = 0

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class EvalResult:
    overall: Metrics
    bins: dict[str, Metrics] = field(default_factory=dict)
    #: e.g. "height prior": {"dist_err", "dist_rel_err", "factor", "dist_err_unscaled", ...}
    baselines: dict[str, dict] = field(default_factory=dict)
    kp_threshold: float | None = None

    def to_dict(self) -> dict:
        return {
            "overall": self.overall.to_dict(),
            "bins": {k: v.to_dict() for k, v in self.bins.items()},
            "baselines": self.baselines,
            "kp_threshold": self.kp_threshold,
        }


#: the stature the height prior assumes (metres)
PRIOR_HEIGHT_M = 1.7


def apply_keypoint_rule(data: TrajectoryData, threshold: float) -> TrajectoryData:
    """``data`` with every keypoint the pipeline's rule drops zeroed (x, y and confidence):
    under ``threshold`` confidence, unless fewer than ``MIN_KEPT`` reach it
    (:func:`mtvideo.pose.rule.kept_keypoints`), exactly as ``mtvideo process`` prepares
    keypoints for the localizer."""
    from mtvideo.pose.rule import kept_keypoints

    kps = np.array(data.keypoints, dtype=np.float32, copy=True)
    kps[~kept_keypoints(kps[..., 2], threshold)] = 0.0
    return replace(data, keypoints=kps)


def height_prior(keypoints: np.ndarray, K: np.ndarray) -> np.ndarray:
    """r = f_y · 1.7 m / (vertical extent of the keypoints with confidence > 0); NaN if < 2."""
    vis = keypoints[..., 2] > 0
    ys = np.where(vis, keypoints[..., 1], np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        h_px = np.nanmax(ys, axis=-1) - np.nanmin(ys, axis=-1)
    h_px = np.where(vis.sum(-1) >= 2, h_px, np.nan)
    return np.asarray(K)[..., 1, 1] * PRIOR_HEIGHT_M / np.maximum(h_px, 1.0)


def best_scale(estimate: np.ndarray, truth: np.ndarray) -> float:
    """The factor s minimising mean |s·estimate − truth| (estimate > 0): the median of
    truth/estimate weighted by estimate."""
    ratio = truth / estimate
    order = np.argsort(ratio)
    w = np.cumsum(estimate[order])
    return float(ratio[order][np.searchsorted(w, 0.5 * w[-1])])


def _mean(a: np.ndarray) -> float:
    return float(a.mean()) if a.size else float("nan")


@torch.no_grad()
def localize_prepared(
    model, p: Prepared, batch_size: int = 512, length: int | None = None, with_sigma: bool = False
):
    """Causal world positions (N, T, 3) and distances (N, T) for a prepared dataset (and the
    Laplace scales (N, T) with ``with_sigma``).

    ``length`` limits the localizer to the first ``length`` steps (the observation)."""
    was = model.training
    model.eval()
    worlds, dists, sigmas = [], [], []
    T = p.x.shape[1] if length is None else length
    for start in range(0, len(p), batch_size):
        idx = slice(start, start + batch_size)
        x, det, tgt = p.batch(idx)
        raw = model.localize_raw(x[:, :T], det[:, :T])
        d = decode(raw)
        worlds.append(cam_to_world(d.xyz_cam, tgt.R_world_from_cam[:, :T], tgt.cam_center[:, :T]))
        dists.append(d.r)
        sigmas.append(d.sigma_m)
    model.train(was)
    if with_sigma:
        return torch.cat(worlds).cpu(), torch.cat(dists).cpu(), torch.cat(sigmas).cpu()
    return torch.cat(worlds).cpu(), torch.cat(dists).cpu()


def localization_errors(model, p: Prepared, batch_size: int = 512):
    """Per-frame BEV errors, |r_hat - r| and true r of the scored frames (1-D arrays), the
    heading errors (degrees) and true r of the scored moving steps, then the scored frames'
    Laplace scales b and their (sequence, step) mask (N, T)."""
    world, dist, sigma = localize_prepared(model, p, batch_size, with_sigma=True)
    t = p.targets
    m = t.valid.cpu()
    truth = t.pos_world.cpu()[..., :2]
    bev = torch.linalg.vector_norm(world[..., :2] - truth, dim=-1)
    r = t.r.cpu()
    heading, r_step = heading_errors(world[..., :2], truth, m, r)
    derr = (dist - r).abs()[m].numpy()
    return bev[m].numpy(), derr, r[m].numpy(), heading, r_step, sigma[m].numpy(), m.numpy()


def heading_errors(est, truth, valid, r, min_step: float = 0.1):
    """Angles (degrees) between estimated and true steps of (N, T, 2) tracks, and the true
    distance at the step's end, over valid consecutive frames with a true step >= ``min_step``."""
    v_est = est[:, 1:] - est[:, :-1]
    v_true = truth[:, 1:] - truth[:, :-1]
    keep = valid[:, 1:] & valid[:, :-1] & (torch.linalg.vector_norm(v_true, dim=-1) >= min_step)
    cross = v_est[..., 0] * v_true[..., 1] - v_est[..., 1] * v_true[..., 0]
    dot = (v_est * v_true).sum(-1)
    angle = torch.rad2deg(torch.atan2(cross.abs(), dot))
    return angle[keep].numpy(), r[:, 1:][keep].numpy()


@torch.no_grad()
def prediction_errors(model, p: Prepared, obs_len: int, pred_len: int, batch_size: int = 512):
    """Per-sequence ADE, FDE (NaN if the last step has no truth) and true distance at the last
    observed step, for the sequences that qualify."""
    T = p.x.shape[1]
    if obs_len + pred_len > T:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    ok = p.detected[:, :obs_len].all(1).cpu() & p.has_truth[:, obs_len - 1].cpu()
    if not bool(ok.any()):
        return np.zeros(0), np.zeros(0), np.zeros(0)
    world, _, b = localize_prepared(model, p, batch_size, length=obs_len, with_sigma=True)
    sigma = SIGMA_PER_B * b  # each observed step's noise, as the pipeline hands it over
    was = model.training
    model.eval()
    preds = []
    for start in range(0, len(p), batch_size):
        sl = slice(start, start + batch_size)
        obs = world[sl, :, :2].to(p.x.device)
        preds.append(model.predict_relative(obs, sigma=sigma[sl].to(p.x.device)).cpu())
    model.train(was)
    pred = torch.cat(preds)
    t = p.targets
    future = t.pos_world.cpu()[:, obs_len : obs_len + pred_len, :2]
    fmask = p.has_truth.cpu()[:, obs_len : obs_len + pred_len]
    err = torch.linalg.vector_norm(pred - future, dim=-1)
    ok = ok & fmask.any(1)
    ade = ((err * fmask).sum(1) / fmask.sum(1).clamp_min(1))[ok].numpy()
    fde = torch.where(fmask[:, -1], err[:, -1], float("nan"))[ok].numpy()
    r_last = t.r.cpu()[:, obs_len - 1][ok].numpy()
    return ade, fde, r_last


def evaluate(
    model,
    data: TrajectoryData | Prepared,
    batch_size: int = 512,
    kp_threshold: float | None = None,
) -> EvalResult:
    """All metrics of ``model`` on ``data`` (see the module docstring); with ``kp_threshold``
    (TrajectoryData only) the keypoints go through the pipeline's confidence rule first."""
    priors: dict[str, np.ndarray] = {}
    if isinstance(data, TrajectoryData):
        K = np.asarray(data.K)[:, None]
        if kp_threshold is not None:
            every = np.asarray(data.keypoints, np.float64)
            priors["height prior, every keypoint"] = height_prior(every, K)
            data = apply_keypoint_rule(data, kp_threshold)
        priors["height prior"] = height_prior(np.asarray(data.keypoints, np.float64), K)
    elif kp_threshold is not None:
        raise ValueError("kp_threshold needs TrajectoryData, not Prepared")
    p = data if isinstance(data, Prepared) else prepare(data, model.localizer.config.zero_missing)
    bev, derr, r, heading, r_step, b, scored = localization_errors(model, p, batch_size)
    rel = 100.0 * derr / r
    covered = derr <= math.log(2.0) * b
    ade, fde, r_last = prediction_errors(model, p, model.obs_len, model.pred_len, batch_size)

    def metrics(lm, pm, hm) -> Metrics:
        f = fde[pm]
        f = f[np.isfinite(f)]
        return Metrics(
            loc_ade=_mean(bev[lm]),
            dist_err=_mean(derr[lm]),
            dist_rel_err=_mean(rel[lm]),
            dist_coverage=_mean(covered[lm].astype(np.float64)),
            loc_frames=int(lm.sum()),
            heading_err=_mean(heading[hm]),
            heading_steps=int(hm.sum()),
            pred_ade=_mean(ade[pm]),
            pred_fde=_mean(f),
            pred_sequences=int(pm.sum()),
        )

    every = (np.ones(len(bev), bool), np.ones(len(ade), bool), np.ones(len(heading), bool))
    result = EvalResult(overall=metrics(*every), kp_threshold=kp_threshold)
    for name, prior in sorted(priors.items()):
        result.baselines[name] = _prior_row(prior[scored], r)
    for lo, hi, name in BINS:
        result.bins[name] = metrics(
            (r >= lo) & (r < hi), (r_last >= lo) & (r_last < hi), (r_step >= lo) & (r_step < hi)
        )
    return result


def _prior_row(prior: np.ndarray, r: np.ndarray) -> dict:
    """The height prior on the localizer's frames: as is and with its best single factor."""
    ok = np.isfinite(prior)
    if not ok.any():
        return {"frames": 0}
    factor = best_scale(prior[ok], r[ok])
    err = np.abs(factor * prior[ok] - r[ok])
    raw = prior[ok] - r[ok]
    return {
        "frames": int(ok.sum()),
        "frames_without_keypoints": int((~ok).sum()),
        "factor": factor,
        "dist_err": float(err.mean()),
        "dist_rel_err": float(100.0 * (err / r[ok]).mean()),
        "dist_err_unscaled": float(np.abs(raw).mean()),
        "bias_unscaled": float(raw.mean()),
    }
