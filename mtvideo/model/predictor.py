"""The trajectory predictor of MonoTransmotion (Social-Transmotion style, single agent).

Tokens: the observed BEV positions relative to the last observed one, the future slots filled
with that last value (zeros), embedded by Linear(2->128). A learned time embedding (64 numbers)
is added on the even channels and a learned agent embedding (64) on the odd channels, as in the
released code. A "local" encoder (6 layers) and a "global" encoder (4 layers), each post-LN,
d 128, 4 heads, feed-forward 512, with residuals, then Linear(128->2) per token; the outputs at
the future slots are the predicted offsets from the last observed position.

With ``residual="cv"`` (our recipe; the released model has none) the outputs are corrections to
the constant-velocity extrapolation of the last observed step, and the output layer starts at
zero: training begins at the strongest simple baseline instead of at "stand still", and the
network spends its capacity on how people deviate from a straight line.

With ``noise_input`` each token also carries its step's position noise σ (metres per axis; the
pipeline derives it from the ground position's Laplace scale), so one network learns how far to
trust the observed velocity. Its output then corrects a blend of constant velocity and the
least-squares line through the observed steps, g·(line + correction) + (1 − g)·constant
velocity with g = σ̄² / (σ̄² + τ²) (σ̄ the observed steps' mean σ, τ learned): from exact
positions the predictor is constant velocity, which no correction learned on other scenes beat
on an unseen one (leave one scene out, docs/model_card.md); from noisy ones it starts at the line
fit, which is as good as the Kalman baseline. With ``canonical`` the track is rotated into the
frame of its observed displacement before the network sees it and back after, so the prediction
turns with the track.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

from mtvideo.model.baselines import constant_velocity
from mtvideo.model.localizer import TimeEmbedding, encoder

RESIDUALS = ("none", "cv")
#: per-axis standard deviation of a ground position whose Laplace scale is b, per unit b: the
#: error whose magnitude has median b·ln 2 (the documented meaning of b) as an isotropic Gaussian
#: has σ = b·ln 2 / √(2 ln 2) = b·√(ln 2 / 2)
SIGMA_PER_B = math.sqrt(math.log(2.0) / 2.0)


@dataclass(frozen=True)
class PredictorConfig:
    """Architecture of :class:`Predictor` (defaults: the released ``traj_pred.yaml``)."""

    obs_len: int = 4
    pred_len: int = 6
    d_model: int = 128
    n_heads: int = 4
    n_local_layers: int = 6
    n_global_layers: int = 4
    dim_feedforward: int = 512
    dropout: float = 0.1
    residual: str = "none"  # "cv": outputs correct a constant-velocity extrapolation
    noise_input: bool = False  # tokens carry each step's position noise σ (m per axis)
    canonical: bool = False  # see the track in the frame of its observed displacement
    gate_tau_m: float = 0.05  # initial τ of the noise gate (noise_input with residual "cv")

    def __post_init__(self) -> None:
        if self.residual not in RESIDUALS:
            raise ValueError(f"residual must be one of {RESIDUALS}, got {self.residual!r}")
        if self.gate_tau_m <= 0:
            raise ValueError(f"gate_tau_m must be positive, got {self.gate_tau_m}")

    def to_dict(self) -> dict:
        return asdict(self)


class Predictor(nn.Module):
    """Observed relative BEV track (B, obs, 2) -> future offsets (B, pred, 2), metres."""

    def __init__(self, config: PredictorConfig | None = None) -> None:
        super().__init__()
        self.config = config or PredictorConfig()
        c = self.config
        if c.d_model % 2:
            raise ValueError("d_model must be even (time and agent embeddings are interleaved)")
        self.embed = nn.Linear(3 if c.noise_input else 2, c.d_model)
        self.time_embedding = TimeEmbedding(c.obs_len + c.pred_len, c.d_model // 2)
        self.agent_embedding = TimeEmbedding(1, c.d_model // 2)
        self.dropout = nn.Dropout(c.dropout)
        self.local_encoder = encoder(
            c.d_model, c.n_heads, c.n_local_layers, c.dim_feedforward, c.dropout
        )
        self.global_encoder = encoder(
            c.d_model, c.n_heads, c.n_global_layers, c.dim_feedforward, c.dropout
        )
        self.out = nn.Linear(c.d_model, 2)
        if c.residual == "cv":
            nn.init.zeros_(self.out.weight)
            nn.init.zeros_(self.out.bias)
        if c.noise_input and c.residual == "cv":
            self.log_gate_tau = nn.Parameter(torch.tensor(math.log(c.gate_tau_m)))

    @property
    def takes_noise(self) -> bool:
        """Whether :meth:`forward` reads the observed steps' noise σ."""
        return self.config.noise_input

    def position_embedding(self) -> torch.Tensor:
        """(obs + pred, d_model): time embedding on the even channels, agent on the odd ones."""
        T = self.config.obs_len + self.config.pred_len
        w = self.embed.weight
        pos = torch.zeros(T, self.config.d_model, dtype=w.dtype, device=w.device)
        pos[:, 0::2] = self.time_embedding(T)
        pos[:, 1::2] = self.agent_embedding(1).expand(T, -1)
        return pos

    def forward(self, obs_rel: torch.Tensor, sigma: torch.Tensor | None = None) -> torch.Tensor:
        """obs_rel (B, obs, 2) relative to the last observed step; sigma (B, obs) each step's
        position noise in metres per axis (read with ``noise_input``; None: exact positions)."""
        c = self.config
        B, n_obs, _ = obs_rel.shape
        if n_obs != c.obs_len:
            raise ValueError(f"predictor expects {c.obs_len} observed steps, got {n_obs}")
        rot = _canonical_rotation(obs_rel) if c.canonical else None
        seen = obs_rel if rot is None else obs_rel @ rot
        s = obs_rel.new_zeros(B, n_obs) if sigma is None else sigma.to(obs_rel.dtype)
        if s.shape != (B, n_obs):
            raise ValueError(f"sigma must have shape ({B}, {n_obs}), got {tuple(s.shape)}")
        tokens = torch.cat([seen, seen[:, -1:].expand(B, c.pred_len, 2)], dim=1)
        if c.noise_input:
            sn = torch.cat([s, s[:, -1:].expand(B, c.pred_len)], dim=1)
            tokens = torch.cat([tokens, sn[..., None]], dim=-1)
        h = self.embed(tokens.to(self.embed.weight.dtype))
        h = self.dropout(h + self.position_embedding().to(h.dtype))
        h = self.local_encoder(h) + h
        h = self.global_encoder(h) + h
        out = self.out(h[:, c.obs_len :].to(self.out.weight.dtype)).to(obs_rel.dtype)
        if rot is not None:
            out = out @ rot.transpose(1, 2)
        if c.residual == "cv":
            rel = obs_rel.to(out.dtype)
            cv = constant_velocity(rel, c.pred_len)
            if c.noise_input:
                mean2 = s.to(out.dtype).mean(1).square()
                tau2 = torch.exp(2 * self.log_gate_tau).to(out.dtype)
                gate = (mean2 / (mean2 + tau2))[:, None, None]
                out = gate * (line_fit(rel, c.pred_len) - cv + out)
            out = out + cv
        return out


def line_fit(obs: torch.Tensor, steps: int) -> torch.Tensor:
    """(B, obs, 2) -> (B, steps, 2): the least-squares straight line through the observed steps,
    extrapolated. From noisy steps its velocity is ten times less variable than the last step's
    (4 steps), which is what a Kalman filter's estimate amounts to over so short a track."""
    n = obs.shape[1]
    t = torch.arange(n, dtype=obs.dtype, device=obs.device) - (n - 1)
    tc = t - t.mean()
    mean = obs.mean(1, keepdim=True)
    v = (tc[None, :, None] * (obs - mean)).sum(1, keepdim=True) / tc.square().sum()
    k = torch.arange(1, steps + 1, dtype=obs.dtype, device=obs.device)
    return mean + v * (k - t.mean())[None, :, None]


def _canonical_rotation(obs_rel: torch.Tensor) -> torch.Tensor:
    """(B, 2, 2) rotations R with ``obs_rel @ R`` putting the observed displacement (first ->
    last step) on +x; identity for a track that did not move."""
    d = obs_rel[:, -1] - obs_rel[:, 0]
    n = torch.linalg.vector_norm(d, dim=-1, keepdim=True)
    moved = n > 1e-6
    u = torch.where(moved, d / n.clamp_min(1e-6), d.new_tensor([1.0, 0.0]))
    cos, sin = u[:, 0], u[:, 1]
    # row vectors: p @ R = (p·u, p·u⊥), i.e. R = [[cos, -sin], [sin, cos]]
    return torch.stack([torch.stack([cos, -sin], -1), torch.stack([sin, cos], -1)], 1)
