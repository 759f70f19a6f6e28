"""Losses of MonoTransmotion (paper eqs. 1-5), masked for missing frames.

* Laplace loss on the relative distance error: ``|1 - r_hat / r| * exp(-s) + s`` (the released
  code adds constants, 0.01 + 2, that change no gradient; they are left out).
* L1 on theta and psi, and on the normalised box size and the (sin, cos) of the allocentric yaw
  (the released recipe's tasks ``x, y, h, w, l, ori``, each weight 1).
* ``L_dir = mean(1 - cos)`` between consecutive estimated and true world-XY displacements. The
  estimated trajectory uses ``z`` (the released code used ``z^2``), and displacement pairs whose
  true length is below ``min_displacement`` are left out: the direction of a standing person's
  step is noise.
* Trajectory loss: the mean Euclidean error over the future steps, metres (the released code
  multiplies it by 100).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from mtvideo.model.geometry import BOX_MEAN, BOX_STD, cam_to_world
from mtvideo.model.localizer import decode


def _masked_mean(values: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    if mask is None:
        return values.mean()
    mask = mask.to(values.dtype)
    while mask.dim() < values.dim():
        mask = mask.unsqueeze(-1)
    mask = mask.expand_as(values)
    return (values * mask).sum() / mask.sum().clamp_min(1.0)


def laplace_loss(r_hat, s, r_true, mask=None) -> torch.Tensor:
    """Mean of ``|1 - r_hat / r_true| * exp(-s) + s`` over the unmasked frames."""
    values = torch.abs(1.0 - r_hat / r_true) * torch.exp(-s) + s
    return _masked_mean(values, mask)


def l1_loss(pred, target, mask=None) -> torch.Tensor:
    """Mean absolute error over the unmasked entries."""
    return _masked_mean(torch.abs(pred - target), mask)


def directional_loss(
    traj_pred: torch.Tensor,
    traj_true: torch.Tensor,
    valid: torch.Tensor | None = None,
    min_displacement: float = 0.1,
) -> torch.Tensor:
    """``mean(1 - cos)`` between consecutive displacements (B, T, D) of two trajectories.

    A pair (t-1, t) counts if both frames are valid and the true displacement is at least
    ``min_displacement`` metres; with no such pair the loss is 0 (still differentiable).
    """
    v_pred = traj_pred[:, 1:] - traj_pred[:, :-1]
    v_true = traj_true[:, 1:] - traj_true[:, :-1]
    n_true = torch.linalg.vector_norm(v_true, dim=-1)
    n_pred = torch.linalg.vector_norm(v_pred, dim=-1)
    cos = (v_pred * v_true).sum(-1) / (n_pred.clamp_min(1e-6) * n_true.clamp_min(1e-6))
    keep = n_true >= min_displacement
    if valid is not None:
        keep = keep & valid[:, 1:] & valid[:, :-1]
    if not bool(keep.any()):
        return (traj_pred * 0.0).sum()
    return _masked_mean(1.0 - cos, keep)


def trajectory_loss(pred: torch.Tensor, target: torch.Tensor, mask=None) -> torch.Tensor:
    """Mean Euclidean distance (metres) between (B, T, 2) trajectories over unmasked steps."""
    return _masked_mean(torch.linalg.vector_norm(pred - target, dim=-1), mask)


@dataclass
class LocTargets:
    """Per-frame supervision of the localizer, all (B, T) unless noted (see ``data.targets``)."""

    theta: torch.Tensor
    psi: torch.Tensor
    r: torch.Tensor
    box_size: torch.Tensor  # (B, T, 3) metres (per sequence, repeated)
    sin_cos: torch.Tensor  # (B, T, 2) of the allocentric yaw
    pos_world: torch.Tensor  # (B, T, 3)
    R_world_from_cam: torch.Tensor  # (B, T, 3, 3)
    cam_center: torch.Tensor  # (B, T, 3)
    valid: torch.Tensor  # (B, T) bool: detected and the true position known (loss frames)
    has_truth: torch.Tensor | None = None  # (B, T) bool: true position known (None: = valid)


def localization_loss(
    raw: torch.Tensor, tgt: LocTargets, lambda_dir: float = 0.05, min_displacement: float = 0.1
) -> tuple[torch.Tensor, dict[str, torch.Tensor], torch.Tensor]:
    """Total loss, its terms, and the estimated world trajectory (B, T, 3) (differentiable)."""
    m = tgt.valid
    mean = torch.tensor(BOX_MEAN, dtype=raw.dtype, device=raw.device)
    box_n = (tgt.box_size - mean) / BOX_STD
    terms = {
        "laplace": laplace_loss(raw[..., 2], raw[..., 3], tgt.r, m),
        "theta": l1_loss(raw[..., 0], tgt.theta, m),
        "psi": l1_loss(raw[..., 1], tgt.psi, m),
        "h": l1_loss(raw[..., 4], box_n[..., 0], m),
        "w": l1_loss(raw[..., 5], box_n[..., 1], m),
        "l": l1_loss(raw[..., 6], box_n[..., 2], m),
        "ori": l1_loss(raw[..., 7:9], tgt.sin_cos, m),
    }
    world = cam_to_world(decode(raw).xyz_cam, tgt.R_world_from_cam, tgt.cam_center)
    if lambda_dir > 0 and raw.shape[1] > 1:
        terms["dir"] = directional_loss(world[..., :2], tgt.pos_world[..., :2], m, min_displacement)
        total = sum(terms.values()) - terms["dir"] + lambda_dir * terms["dir"]
    else:
        total = sum(terms.values())
    return total, terms, world
