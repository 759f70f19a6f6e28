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


@dataclass
class Prepared:
    """Whole-dataset tensors: localizer input ``x`` (N, T, 34), ``detected`` (N, T) (a detection
    exists), ``has_truth`` (N, T) (the true position is known), and the localizer targets."""

    x: torch.Tensor
    detected: torch.Tensor
    has_truth: torch.Tensor
    targets: LocTargets

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def batch(self, idx) -> tuple[torch.Tensor, torch.Tensor, LocTargets]:
        """(x, detected, targets) of the sequences ``idx``."""
        t = self.targets
        sub = LocTargets(**{k: getattr(t, k)[idx] for k in t.__dataclass_fields__})
        return self.x[idx], self.detected[idx], sub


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
    prepared = Prepared(x=x, detected=detected, has_truth=truth_ok, targets=targets)
    return prepared if str(device) == "cpu" else _to(prepared, device)


def _to(p: Prepared, device) -> Prepared:
    t = p.targets
    tt = LocTargets(**{k: getattr(t, k).to(device) for k in t.__dataclass_fields__})
    return Prepared(p.x.to(device), p.detected.to(device), p.has_truth.to(device), tt)
