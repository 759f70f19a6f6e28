"""Baselines in the same interfaces as the MonoTransmotion modules.

* :class:`MonoLocoMLP` - MonoLoco's single-frame residual MLP localizer (34 -> 9 per frame, the
  same output layout as :class:`~mtvideo.model.localizer.Localizer`).
* :class:`ConstantVelocity` and :class:`KalmanPredictor` - rule-based predictors with the
  :class:`~mtvideo.model.predictor.Predictor` interface (relative observed track (B, obs, 2) ->
  future offsets (B, pred, 2)); the Kalman filter is a batched constant-velocity filter in torch.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from mtvideo.model.localizer import N_OUT


@dataclass(frozen=True)
class MonoLocoConfig:
    hidden: int = 1024
    n_stages: int = 3
    dropout: float = 0.2
    zero_missing: bool = True
    seq_len: int = 0  # no limit: every frame is independent
    causal: bool = True  # trivially: a frame sees only itself

    def to_dict(self) -> dict:
        return asdict(self)


class _Block(nn.Module):
    def __init__(self, size: int, dropout: float) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(size, size),
            nn.BatchNorm1d(size),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(size, size),
            nn.BatchNorm1d(size),
            nn.ReLU(),
            nn.Dropout(dropout),
        )

    def forward(self, x):
        return x + self.net(x)


class MonoLocoMLP(nn.Module):
    """Single-frame localizer: each valid frame is mapped independently (x (B, T, 34))."""

    def __init__(self, config: MonoLocoConfig | None = None) -> None:
        super().__init__()
        self.config = config or MonoLocoConfig()
        c = self.config
        self.inp = nn.Sequential(
            nn.Linear(34, c.hidden), nn.BatchNorm1d(c.hidden), nn.ReLU(), nn.Dropout(c.dropout)
        )
        self.blocks = nn.Sequential(*[_Block(c.hidden, c.dropout) for _ in range(c.n_stages)])
        self.out = nn.Linear(c.hidden, N_OUT)

    def forward(self, x: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
        B, T, _ = x.shape
        if valid is None:
            valid = torch.ones(B, T, dtype=torch.bool, device=x.device)
        out = x.new_zeros(B, T, N_OUT)
        rows = x[valid].to(self.inp[0].weight.dtype)
        if rows.shape[0] == 1 and self.training:  # BatchNorm needs two rows to train
            out[valid] = self._rows(rows.expand(2, -1))[:1]
        elif rows.shape[0]:
            out[valid] = self._rows(rows)
        return out

    def _rows(self, rows: torch.Tensor) -> torch.Tensor:
        return self.out(self.blocks(self.inp(rows)).to(self.out.weight.dtype)).float()


@dataclass(frozen=True)
class RuleConfig:
    obs_len: int = 4
    pred_len: int = 6
    dt: float = 0.5  # seconds per step (2 Hz)
    accel_std: float = 1.0  # Kalman process noise, m/s^2
    meas_std: float = 0.5  # Kalman measurement noise, m

    def to_dict(self) -> dict:
        return asdict(self)


def constant_velocity(obs: torch.Tensor, steps: int) -> torch.Tensor:
    """(B, obs, 2) -> (B, steps, 2): the last observed step repeated ``steps`` times."""
    v = obs[:, -1] - obs[:, -2]
    k = torch.arange(1, steps + 1, dtype=obs.dtype, device=obs.device)
    return obs[:, -1:] + v[:, None] * k[None, :, None]


class ConstantVelocity(nn.Module):
    """Extrapolate the last observed step."""

    def __init__(self, config: RuleConfig | None = None) -> None:
        super().__init__()
        self.config = config or RuleConfig()

    def forward(self, obs_rel: torch.Tensor) -> torch.Tensor:
        return constant_velocity(obs_rel, self.config.pred_len)


class KalmanPredictor(nn.Module):
    """Constant-velocity Kalman filter over the observed steps, then open-loop prediction."""

    def __init__(self, config: RuleConfig | None = None) -> None:
        super().__init__()
        self.config = config or RuleConfig()

    def forward(self, obs_rel: torch.Tensor) -> torch.Tensor:
        c = self.config
        B = obs_rel.shape[0]
        dt, dtype, dev = c.dt, obs_rel.dtype, obs_rel.device
        F = torch.eye(4, dtype=dtype, device=dev)
        F[0, 2] = F[1, 3] = dt
        G = torch.tensor([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]], dtype=dtype)
        Q = (G @ G.T).to(dev) * c.accel_std**2
        H = torch.eye(2, 4, dtype=dtype, device=dev)
        Rm = torch.eye(2, dtype=dtype, device=dev) * c.meas_std**2
        x = torch.cat([obs_rel[:, 0], (obs_rel[:, 1] - obs_rel[:, 0]) / dt], -1)
        P = torch.diag(torch.tensor([1.0, 1.0, 2.0 / dt**2, 2.0 / dt**2], dtype=dtype))
        P = (P.to(dev) * c.meas_std**2).expand(B, 4, 4)
        for t in range(1, obs_rel.shape[1]):
            x = x @ F.T
            P = F @ P @ F.T + Q
            S = H @ P @ H.T + Rm
            Kg = P @ H.T @ torch.linalg.inv(S)
            x = x + (Kg @ (obs_rel[:, t] - x @ H.T)[..., None])[..., 0]
            P = (torch.eye(4, dtype=dtype, device=dev) - Kg @ H) @ P
        out = []
        for _ in range(c.pred_len):
            x = x @ F.T
            out.append(x[:, :2])
        return torch.stack(out, 1)
