"""Training stages L (localizer), T (predictor, localizer frozen) and LT (joint, end to end).

Every stage shuffles the training sequences each epoch (seeded), evaluates a validation metric
after each epoch on the validation split only (L: localization ADE; T and LT: prediction ADE),
and keeps the weights of the best epoch. In LT the camera->world transform is done in torch, so
the prediction loss reaches the localizer, and the localization loss is weighted ``w_loc > 0``.
"""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from mtvideo.errors import InputError
from mtvideo.model.batches import Prepared, prepare
from mtvideo.model.checkpoint import save_checkpoint
from mtvideo.model.data import TrajectoryData
from mtvideo.model.evaluate import localization_errors, localize_prepared, prediction_errors
from mtvideo.model.losses import localization_loss, trajectory_loss
from mtvideo.model.settings import STAGE_DEFAULTS, STAGES, TrainSettings

log = logging.getLogger(__name__)


@dataclass
class EpochLog:
    epoch: int
    train_loss: float
    metric: float
    improved: bool
    seconds: float


@dataclass
class TrainResult:
    stage: str
    metric_name: str
    best_epoch: int
    best_metric: float
    epochs: list[EpochLog] = field(default_factory=list)
    sequences_per_s: float = float("nan")

    def history_entry(self, settings: TrainSettings, provenance: dict) -> dict:
        return {
            "stage": self.stage,
            "settings": settings.to_dict(),
            "data": provenance,
            "metric": self.metric_name,
            "best_epoch": self.best_epoch,
            "best_metric": self.best_metric,
            "epochs_run": len(self.epochs),
            "val_curve": [e.metric for e in self.epochs],
        }


def _select(p: Prepared, stage: str, obs: int, pred: int, where: str) -> torch.Tensor:
    if stage == "localizer":
        idx = p.targets.valid.any(1)
    else:
        if p.x.shape[1] < obs + pred:
            raise InputError(
                f"sequences of {p.x.shape[1]} steps; the predictor needs {obs + pred}", where
            )
        idx = p.detected[:, :obs].all(1) & p.has_truth[:, obs : obs + pred].any(1)
    idx = torch.nonzero(idx).flatten()
    if idx.numel() == 0:
        raise InputError(f"no usable sequences for the {stage} stage", where)
    return idx


def rule_thresholds(rule: str) -> tuple[float, ...]:
    """The confidence thresholds of a ``keypoint_rule`` ("openpifpaf,yolo", "0.15", ...)."""
    from mtvideo.pose.base import model_keypoint_threshold

    out = []
    for token in (t.strip() for t in rule.split(",")):
        if not token:
            continue
        try:
            value = float(token)
        except ValueError:
            value = model_keypoint_threshold(token)  # InputError names an unknown backend
        if not 0.0 <= value <= 1.0:
            raise InputError(f"keypoint rule {token!r}: a threshold must lie in [0, 1]")
        out.append(value)
    return tuple(out)


def _draw_thresholds(rule: tuple[float, ...], n: int, gen: torch.Generator) -> torch.Tensor:
    pick = torch.randint(len(rule), (n,), generator=gen)
    return torch.tensor(rule, dtype=torch.float32)[pick]


def train(
    model,
    stage: str,
    train_data: TrajectoryData,
    val_data: TrajectoryData,
    settings: TrainSettings | None = None,
    *,
    checkpoint: str | Path | None = None,
    history: list[dict] | None = None,
    provenance: dict | None = None,
    on_batch: Callable[[int, int], None] | None = None,
    on_epoch: Callable[[EpochLog], None] | None = None,
) -> TrainResult:
    """Train ``model`` in place for ``stage``; the best validation epoch's weights are kept.

    ``checkpoint``: written (atomically) whenever the validation metric improves, with
    ``history`` (earlier stages) + this stage's entry. ``on_batch(done, total)`` and
    ``on_epoch(log)`` report progress.
    """
    s = _stage_settings(stage, settings)
    torch.manual_seed(s.seed)
    gen = torch.Generator().manual_seed(s.seed)
    dev = model.device
    zm = model.localizer.config.zero_missing
    ptr = prepare(train_data, zm, dev)
    pval = prepare(val_data, zm, dev)
    rule = rule_thresholds(s.keypoint_rule)
    if rule and stage == "predictor":
        raise InputError("the keypoint rule applies to stages that train the localizer")
    if rule:  # each validation sequence gets one fixed draw, so epochs compare alike
        val_gen = torch.Generator().manual_seed(s.seed + 1)
        pval = pval.with_rule(_draw_thresholds(rule, len(pval), val_gen).to(dev))
    obs, pred = model.obs_len, model.pred_len
    idx_train = _select(ptr, stage, obs, pred, train_data.source or "train data")
    _select(pval, stage, obs, pred, val_data.source or "validation data")
    metric_name = "val_loc_ade_m" if stage == "localizer" else "val_pred_ade_m"
    provenance = dict(provenance or {})
    provenance.setdefault("train", train_data.source)
    provenance.setdefault("val", val_data.source)
    provenance.update(n_train=len(train_data), n_val=len(val_data))
    epochs = _Epochs(model, stage, s, ptr, rule, gen, _optimizers(model, stage, s))

    result = TrainResult(stage, metric_name, best_epoch=-1, best_metric=math.inf)
    best_state = copy.deepcopy(model.state_dict())
    seen, train_time = 0, 0.0
    for epoch in range(s.epochs):
        t0 = time.perf_counter()
        total, count = epochs.run(epoch, idx_train, on_batch)
        train_time += time.perf_counter() - t0
        seen += count
        metric = _validate(model, stage, pval)
        improved = metric < result.best_metric
        if improved:
            result.best_metric, result.best_epoch = metric, epoch
            best_state = copy.deepcopy(model.state_dict())
            if checkpoint is not None:
                entry = result.history_entry(s, provenance)
                save_checkpoint(checkpoint, model, [*(history or []), entry])
        ep = EpochLog(epoch, total / max(count, 1), metric, improved, time.perf_counter() - t0)
        result.epochs.append(ep)
        log.debug("epoch %d loss %.4f %s %.3f", epoch, ep.train_loss, metric_name, metric)
        if on_epoch:
            on_epoch(ep)
    model.load_state_dict(best_state)
    model.eval()
    result.sequences_per_s = seen / train_time if train_time > 0 else float("nan")
    if checkpoint is not None and result.best_epoch >= 0:
        save_checkpoint(checkpoint, model, [*(history or []), result.history_entry(s, provenance)])
    return result


def _stage_settings(stage: str, settings: TrainSettings | None) -> TrainSettings:
    """The stage's settings (its defaults if None), checked; the joint stage trains on truth."""
    if stage not in STAGES:
        raise InputError(f"unknown stage {stage!r}; use one of {', '.join(STAGES)}")
    s = settings or STAGE_DEFAULTS[stage]
    if stage == "joint" and s.target != "truth":
        s = replace(s, target="truth")
    if s.target not in ("estimated", "truth"):
        raise InputError(f"unknown target {s.target!r}; use estimated or truth")
    for name in ("clean_fraction", "occlude_fraction", "sparse_fraction"):
        if not 0.0 <= getattr(s, name) <= 1.0:
            raise InputError(f"{name} must be in [0, 1], got {getattr(s, name)}")
    return s


def _optimizers(model, stage: str, s: TrainSettings) -> list[tuple[torch.optim.Optimizer, list]]:
    """(optimizer, its parameters) for the parts ``stage`` trains."""
    params_loc = list(model.localizer.parameters())
    params_pred = list(model.predictor.parameters())
    opts = []
    if stage == "localizer":
        opts.append((torch.optim.Adam(params_loc, lr=s.lr), params_loc))
    elif stage == "predictor":
        opts.append((torch.optim.Adam(params_pred, lr=s.lr), params_pred))
    else:
        opts.append((torch.optim.Adam(params_loc, lr=s.lr_localizer), params_loc))
        opts.append((torch.optim.Adam(params_pred, lr=s.lr), params_pred))
    if stage != "localizer" and not params_pred:
        raise InputError(f"the {model.predictor_kind} predictor has nothing to train")
    return opts


def _validate(model, stage: str, pval) -> float:
    """The stage's validation metric: localization or prediction ADE (m)."""
    if stage == "localizer":
        bev = localization_errors(model, pval)[0]
        return float(np.mean(bev))
    ade, _, _ = prediction_errors(model, pval, model.obs_len, model.pred_len)
    return float(np.mean(ade))


class _Epochs:
    """The training epochs of one stage: batches drawn from one generator, augmented, stepped."""

    def __init__(self, model, stage: str, s: TrainSettings, ptr, rule, gen, opts) -> None:
        self.model, self.stage, self.s, self.ptr = model, stage, s, ptr
        self.rule, self.gen, self.opts = rule, gen, opts
        self.frozen_world = None
        if stage == "predictor":  # the frozen localizer's estimates never change: compute once
            frozen_world, _ = localize_prepared(model, ptr)
            self.frozen_world = frozen_world.to(model.device)

    def run(self, epoch: int, idx_train: torch.Tensor, on_batch) -> tuple[float, int]:
        """One epoch over ``idx_train`` in a fresh order; the summed loss and the count."""
        model, stage, s = self.model, self.stage, self.s
        model.localizer.train(stage != "predictor")
        model.predictor.train(stage != "localizer")
        order = idx_train[torch.randperm(len(idx_train), generator=self.gen)]
        n_batches = math.ceil(len(idx_train) / s.batch_size)
        total, count = 0.0, 0
        for b in range(n_batches):
            bi = order[b * s.batch_size : (b + 1) * s.batch_size].to(model.device)
            loss = self._loss(bi)
            if not torch.isfinite(loss):
                raise FloatingPointError(f"non-finite loss at epoch {epoch}, batch {b}")
            loss.backward()
            for opt, params in self.opts:
                torch.nn.utils.clip_grad_norm_(params, s.max_grad_norm)
                opt.step()
            total += loss.detach().item() * len(bi)
            count += len(bi)
            if on_batch:
                on_batch(b + 1, n_batches)
        return total, count

    def _loss(self, bi: torch.Tensor) -> torch.Tensor:
        """The batch ``bi``'s loss, its inputs augmented as the settings say (gradients zeroed)."""
        model, stage, s, ptr, gen = self.model, self.stage, self.s, self.ptr, self.gen
        dev, obs, pred = model.device, model.obs_len, model.pred_len
        x, det, tgt = ptr.batch(bi)
        if self.rule:
            x = ptr.ruled(bi, _draw_thresholds(self.rule, len(bi), gen).to(dev))
        if s.occlude_fraction > 0 and stage != "predictor":
            x = ptr.occluded(bi, x, s.occlude_fraction, gen)
        if s.sparse_fraction > 0 and stage != "predictor":
            x = ptr.sparsified(bi, x, s.sparse_fraction, gen)
        clean = None
        if stage != "localizer" and s.clean_fraction > 0:
            draw = torch.rand(len(bi), generator=gen).to(dev) < s.clean_fraction
            clean = draw & tgt.has_truth[:, :obs].all(1)
        for opt, _ in self.opts:
            opt.zero_grad(set_to_none=True)
        if stage == "localizer":
            loss, _, _ = localization_loss(
                model.localizer(x, det), tgt, s.lambda_dir, s.min_displacement
            )
            return loss
        if stage == "predictor":
            return _traj_loss(model, self.frozen_world[bi], tgt, det, obs, pred, s.target, clean)
        raw, world = model.localize_world(x, det, tgt.R_world_from_cam, tgt.cam_center)
        loss_loc, _, _ = localization_loss(raw, tgt, s.lambda_dir, s.min_displacement)
        loss_traj = _traj_loss(model, world, tgt, det, obs, pred, "truth", clean)
        return s.w_loc * loss_loc + s.w_traj * loss_traj


def _traj_loss(
    model, world, tgt, det, obs: int, pred: int, target: str, clean: torch.Tensor | None = None
) -> torch.Tensor:
    """Prediction loss from estimated world positions; rows in ``clean`` get the true observed
    track as input and the true future as target instead."""
    xy = world[..., :2]
    truth = tgt.valid if tgt.has_truth is None else tgt.has_truth
    if target == "estimated":
        goal = xy[:, obs : obs + pred].detach()
        mask = det[:, obs : obs + pred]
    else:
        goal = tgt.pos_world[:, obs : obs + pred, :2]
        mask = truth[:, obs : obs + pred]
    inputs = xy[:, :obs]
    if clean is not None and bool(clean.any()):
        c = clean[:, None, None]
        inputs = torch.where(c, tgt.pos_world[:, :obs, :2], inputs)
        goal = torch.where(c, tgt.pos_world[:, obs : obs + pred, :2], goal)
        mask = torch.where(clean[:, None], truth[:, obs : obs + pred], mask)
    out = model.predict_relative(inputs)
    return trajectory_loss(out, goal, mask)
