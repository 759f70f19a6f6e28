"""Metrics: localization ADE in BEV and prediction ADE/FDE, overall and by distance bin.

* Localization: the causal estimate of every detected frame with a known true position is turned
  into world XY with that frame's camera pose; the error is the BEV distance to the truth,
  averaged over frames (``loc_ade``). ``dist_err`` is the mean |r_hat - r| (MonoLoco's ALE).
  ``heading_err`` (degrees) is the mean angle between the estimated and the true BEV step
  (t-1 -> t) over consecutive scored frames where the person moved at least 0.1 m: what the
  directional loss is about, and what a predictor reads from the observed track.
* Prediction (sequences with at least obs + pred steps and every observed step detected): the
  localizer sees the observed steps only; the predictor's output is compared with the true
  future world XY. The error is absolute (the anchor is the estimated last observed position,
  so the localization error counts): ADE over the future steps, FDE at the last one.
* Bins by the true camera distance (of the frame for localization, of the last observed step
  for prediction): 0-10, 10-20, 20-30, >30 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from mtvideo.model.batches import Prepared, prepare
from mtvideo.model.data import TrajectoryData
from mtvideo.model.geometry import cam_to_world
from mtvideo.model.localizer import decode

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

    def to_dict(self) -> dict:
        return {
            "overall": self.overall.to_dict(),
            "bins": {k: v.to_dict() for k, v in self.bins.items()},
        }


def _mean(a: np.ndarray) -> float:
    return float(a.mean()) if a.size else float("nan")


@torch.no_grad()
def localize_prepared(model, p: Prepared, batch_size: int = 512, length: int | None = None):
    """Causal world positions (N, T, 3) and distances (N, T) for a prepared dataset.

    ``length`` limits the localizer to the first ``length`` steps (the observation)."""
    was = model.training
    model.eval()
    worlds, dists = [], []
    T = p.x.shape[1] if length is None else length
    for start in range(0, len(p), batch_size):
        idx = slice(start, start + batch_size)
        x, det, tgt = p.batch(idx)
        raw = model.localize_raw(x[:, :T], det[:, :T])
        d = decode(raw)
        worlds.append(cam_to_world(d.xyz_cam, tgt.R_world_from_cam[:, :T], tgt.cam_center[:, :T]))
        dists.append(d.r)
    model.train(was)
    return torch.cat(worlds).cpu(), torch.cat(dists).cpu()


def localization_errors(model, p: Prepared, batch_size: int = 512):
    """Per-frame BEV errors, |r_hat - r| and true r of the scored frames (1-D arrays), and the
    heading errors (degrees) and true r of the scored moving steps."""
    world, dist = localize_prepared(model, p, batch_size)
    t = p.targets
    m = t.valid.cpu()
    truth = t.pos_world.cpu()[..., :2]
    bev = torch.linalg.vector_norm(world[..., :2] - truth, dim=-1)
    r = t.r.cpu()
    heading, r_step = heading_errors(world[..., :2], truth, m, r)
    return bev[m].numpy(), (dist - r).abs()[m].numpy(), r[m].numpy(), heading, r_step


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
    world, _ = localize_prepared(model, p, batch_size, length=obs_len)
    was = model.training
    model.eval()
    preds = []
    for start in range(0, len(p), batch_size):
        obs = world[start : start + batch_size, :, :2].to(p.x.device)
        preds.append(model.predict_relative(obs).cpu())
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


def evaluate(model, data: TrajectoryData | Prepared, batch_size: int = 512) -> EvalResult:
    """All metrics of ``model`` on ``data`` (see the module docstring)."""
    p = data if isinstance(data, Prepared) else prepare(data, model.localizer.config.zero_missing)
    bev, derr, r, heading, r_step = localization_errors(model, p, batch_size)
    ade, fde, r_last = prediction_errors(model, p, model.obs_len, model.pred_len, batch_size)

    def metrics(lm, pm, hm) -> Metrics:
        f = fde[pm]
        f = f[np.isfinite(f)]
        return Metrics(
            loc_ade=_mean(bev[lm]),
            dist_err=_mean(derr[lm]),
            loc_frames=int(lm.sum()),
            heading_err=_mean(heading[hm]),
            heading_steps=int(hm.sum()),
            pred_ade=_mean(ade[pm]),
            pred_fde=_mean(f),
            pred_sequences=int(pm.sum()),
        )

    every = (np.ones(len(bev), bool), np.ones(len(ade), bool), np.ones(len(heading), bool))
    result = EvalResult(overall=metrics(*every))
    for lo, hi, name in BINS:
        result.bins[name] = metrics(
            (r >= lo) & (r < hi), (r_last >= lo) & (r_last < hi), (r_step >= lo) & (r_step < hi)
        )
    return result
