"""Turn :class:`~mtvideo.model.data.TrajectoryData` into torch tensors and targets, once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from mtvideo.model.data import TrajectoryData
from mtvideo.model.geometry import (
    allocentric_from_rotation_y,
    cam_to_spherical,
    normalize_keypoints,
    rotation_y_from_world_yaw,
    world_to_cam,
)
from mtvideo.model.losses import LocTargets
from mtvideo.pose.rule import MIN_KEPT


@dataclass
class Prepared:
    """Whole-dataset tensors: localizer input ``x`` (N, T, 34), ``detected`` (N, T) (a detection
    exists), ``has_truth`` (N, T) (the true position is known), and the localizer targets.

    ``confidence`` (N, T, 17) keeps each keypoint's confidence and ``missing`` (N, 1, 34) the
    input a missing keypoint gets (0 with ``zero_missing``; None then), so that a keypoint rule
    can be applied to a batch (:meth:`ruled`) as ``mtvideo process`` applies it."""

    x: torch.Tensor
    detected: torch.Tensor
    has_truth: torch.Tensor
    targets: LocTargets
    confidence: torch.Tensor | None = None
    missing: torch.Tensor | None = None

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def batch(self, idx) -> tuple[torch.Tensor, torch.Tensor, LocTargets]:
        """(x, detected, targets) of the sequences ``idx``."""
        t = self.targets
        sub = LocTargets(**{k: getattr(t, k)[idx] for k in t.__dataclass_fields__})
        return self.x[idx], self.detected[idx], sub

    def ruled(self, idx, thresholds: torch.Tensor) -> torch.Tensor:
        """The input ``x`` of the sequences ``idx`` with every keypoint whose confidence is below
        its sequence's threshold (``thresholds`` (len(idx),)) made missing: the pipeline's
        keypoint rule (``PoseEstimator.model_keypoint_threshold``, with its floor of
        ``MIN_KEPT`` keypoints: :func:`mtvideo.pose.rule.kept_keypoints`), per sequence."""
        if self.confidence is None:
            raise ValueError("this Prepared has no keypoint confidences")
        conf = self.confidence[idx]
        keep = kept_by_rule(conf, thresholds).repeat_interleave(2, -1)
        gone = 0.0
        if self.missing is not None:
            gone = self.missing[idx] * self.detected[idx][..., None]
        return torch.where(keep, self.x[idx], gone)

    def _keypoints(self, idx, x: torch.Tensor):
        """``x`` as (B, T, 17, 2), the input of a missing keypoint, and which are present."""
        B, T, _ = x.shape
        xy = x.reshape(B, T, 17, 2)
        if self.missing is None:
            gone = torch.zeros((), dtype=x.dtype, device=x.device)
        else:
            gone = self.missing[idx].reshape(-1, 1, 17, 2)
        present = (xy != gone).any(-1) & self.detected[idx][..., None]
        return xy, gone, present

    def occluded(
        self, idx, x: torch.Tensor, share: float, gen: torch.Generator, cut=(0.3, 0.9)
    ) -> torch.Tensor:
        """``x`` (the input of the sequences ``idx``) with the lower body hidden, as a parked
        car or another person hides it, in a share ``share`` of the sequences: over a random
        run of steps, every keypoint below a line at a fraction ``U(*cut)`` of the skeleton's
        height (from its top keypoint) becomes missing. The top keypoint always stays."""
        B, T, _ = x.shape
        dev = x.device
        xy, gone, present = self._keypoints(idx, x)
        y = xy[..., 1]
        top = torch.where(present, y, torch.inf).amin(-1)
        bottom = torch.where(present, y, -torch.inf).amax(-1)
        chosen = torch.rand(B, generator=gen) < share
        frac = torch.empty(B).uniform_(*cut, generator=gen)
        start = torch.randint(T, (B,), generator=gen)
        length = torch.randint(1, T + 1, (B,), generator=gen)
        steps = torch.arange(T)[None]
        run = (steps >= start[:, None]) & (steps < (start + length)[:, None]) & chosen[:, None]
        line = top + frac.to(dev)[:, None] * (bottom - top)
        hide = present & run.to(dev)[..., None] & (y > line[..., None])
        return torch.where(hide[..., None], gone, xy).reshape(B, T, 34)

    def sparsified(
        self, idx, x: torch.Tensor, share: float, gen: torch.Generator, most: int = 8
    ) -> torch.Tensor:
        """``x`` (the input of the sequences ``idx``) cut to its ``k ~ U{1..most}`` most confident
        keypoints in every detected step, in a share ``share`` of the sequences: a person the
        detector sees faintly (small, blurred, dark, half cut by the frame), whose keypoints
        mostly fall under the pipeline's confidence rule. The simulator's people keep at least
        five keypoints; real OpenPifpaf detections keep one to eight in a tenth of KITTI."""
        if self.confidence is None:
            raise ValueError("this Prepared has no keypoint confidences")
        B, T, _ = x.shape
        dev = x.device
        xy, gone, present = self._keypoints(idx, x)
        conf = torch.where(present, self.confidence[idx], -1.0)
        rank = conf.argsort(-1, descending=True).argsort(-1)  # 0 = most confident
        chosen = (torch.rand(B, generator=gen) < share).to(dev)
        k = torch.randint(1, most + 1, (B,), generator=gen).to(dev)
        hide = present & chosen[:, None, None] & (rank >= k[:, None, None])
        return torch.where(hide[..., None], gone, xy).reshape(B, T, 34)

    def with_rule(self, thresholds: torch.Tensor) -> Prepared:
        """A copy whose ``x`` went through :meth:`ruled` for every sequence (one threshold per
        sequence); targets are shared."""
        x = self.ruled(torch.arange(len(self), device=self.x.device), thresholds)
        conf = self.confidence.clone()
        conf[~kept_by_rule(conf, thresholds)] = 0.0
        return Prepared(x, self.detected, self.has_truth, self.targets, conf, self.missing)


def kept_by_rule(conf: torch.Tensor, thresholds: torch.Tensor) -> torch.Tensor:
    """The keypoint rule of :func:`mtvideo.pose.rule.kept_keypoints` on confidences (N, T, 17)
    with one threshold per sequence (N,)."""
    thr = thresholds.to(conf)[:, None, None]
    if MIN_KEPT <= 0:
        return conf >= thr
    kth = conf.sort(-1, descending=True).values[..., MIN_KEPT - 1 : MIN_KEPT]
    return (conf >= torch.minimum(thr, kth)) & (conf > 0)


def prepare(data: TrajectoryData, zero_missing: bool = True, device="cpu") -> Prepared:
    """Compute inputs and targets; missing values become harmless numbers under a mask."""
    f = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)  # noqa: E731
    pos = f(data.pos_world)
    has_truth = torch.isfinite(pos).all(-1)
    R = f(data.R_world_from_cam)
    C = f(data.cam_center)
    pose_ok = torch.isfinite(R).flatten(-2).all(-1) & torch.isfinite(C).all(-1)
    R = torch.where(pose_ok[..., None, None], R, torch.eye(3))
    C = torch.where(pose_ok[..., None], C, 0.0)
    pos = torch.where(has_truth[..., None], pos, 0.0)
    kps = torch.nan_to_num(f(data.keypoints))
    K = f(data.K)
    detected = torch.as_tensor(data.valid) & pose_ok
    x = normalize_keypoints(kps, K[:, None], zero_missing) * detected[..., None]
    confidence = kps[..., 2] * detected[..., None]
    missing = None
    if not zero_missing:  # the input of a keypoint at pixel (0, 0), as the detector leaves it
        missing = normalize_keypoints(torch.zeros(len(K), 1, 17, 3), K[:, None], False)
    xyz = world_to_cam(pos, R, C)
    theta, psi, r = cam_to_spherical(xyz)
    truth_ok = has_truth & pose_ok & (r > 0.1)
    theta = torch.where(truth_ok, theta, 0.0)
    psi = torch.where(truth_ok, psi, 0.0)
    r = torch.where(truth_ok, r, 1.0)
    yaw = torch.nan_to_num(f(data.yaw_world))
    alpha = allocentric_from_rotation_y(rotation_y_from_world_yaw(yaw, R), xyz)
    T = x.shape[1]
    box = torch.nan_to_num(f(data.box_size), nan=1.0)[:, None].expand(-1, T, 3)
    targets = LocTargets(
        theta=theta,
        psi=psi,
        r=r,
        box_size=box.contiguous(),
        sin_cos=torch.stack([torch.sin(alpha), torch.cos(alpha)], -1),
        pos_world=pos,
        R_world_from_cam=R,
        cam_center=C,
        valid=detected & truth_ok,
        has_truth=truth_ok,
    )
    prepared = Prepared(
        x=x,
        detected=detected,
        has_truth=truth_ok,
        targets=targets,
        confidence=confidence,
        missing=missing,
    )
    return prepared if str(device) == "cpu" else _to(prepared, device)


def _to(p: Prepared, device) -> Prepared:
    t = p.targets
    tt = LocTargets(**{k: getattr(t, k).to(device) for k in t.__dataclass_fields__})
    opt = lambda a: None if a is None else a.to(device)  # noqa: E731
    return Prepared(
        p.x.to(device),
        p.detected.to(device),
        p.has_truth.to(device),
        tt,
        opt(p.confidence),
        opt(p.missing),
    )
