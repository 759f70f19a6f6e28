"""Baselines in the same interfaces as the MonoTransmotion modules.

* :class:`MonoLocoMLP` - MonoLoco's single-frame residual MLP localizer (34 -> 9 per frame, the
  same output layout as :class:`~mtvideo.model.localizer.Localizer`).
* :class:`ConstantVelocity` and :class:`KalmanPredictor` - rule-based predictors with the
  :class:`~mtvideo.model.predictor.Predictor` interface (relative observed track (B, obs, 2) ->
  future offsets (B, pred, 2)); the Kalman one is filterpy's filter with a constant-velocity model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from mtvideo.model.localizer import N_OUT

if TYPE_CHECKING:
    from filterpy.kalman import KalmanFilter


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


def cv_kalman_filter(config: RuleConfig) -> KalmanFilter:
    """filterpy's filter set to the constant-velocity model of one track (state x, y, vx, vy).

    The process noise is a white acceleration of ``accel_std`` (Q = G G' σ²); the initial
    covariance is that of a velocity differenced from two measurements of ``meas_std``."""
    from filterpy.kalman import KalmanFilter  # imported here: it loads SciPy's stats (~0.4 s)

    dt, r2 = config.dt, config.meas_std**2
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = np.eye(4)
    kf.F[0, 2] = kf.F[1, 3] = dt
    G = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
    kf.Q = G @ G.T * config.accel_std**2
    kf.H = np.eye(2, 4)
    kf.R = np.eye(2) * r2
    kf.P = np.diag([1.0, 1.0, 2.0 / dt**2, 2.0 / dt**2]) * r2
    return kf


class KalmanPredictor(nn.Module):
    """Constant-velocity Kalman filter over the observed steps, then open-loop prediction.

    Each track runs through filterpy's :class:`~filterpy.kalman.KalmanFilter` in float64 (the
    model of :func:`cv_kalman_filter`, started from the first position and the first step's
    velocity); the output comes back in the input's dtype and device."""

    def __init__(self, config: RuleConfig | None = None) -> None:
        super().__init__()
        self.config = config or RuleConfig()

    def forward(self, obs_rel: torch.Tensor) -> torch.Tensor:
        c = self.config
        obs = obs_rel.detach().cpu().numpy().astype(np.float64)
        kf = cv_kalman_filter(c)
        P0 = kf.P.copy()
        out = np.empty((obs.shape[0], c.pred_len, 2))
        for b, track in enumerate(obs):
            kf.x = np.concatenate([track[0], (track[1] - track[0]) / c.dt])[:, None]
            kf.P = P0.copy()
            for z in track[1:]:
                kf.predict()
                kf.update(z)
            for k in range(c.pred_len):
                kf.predict()
                out[b, k] = kf.x[:2, 0]
        return torch.as_tensor(out, dtype=obs_rel.dtype, device=obs_rel.device)
