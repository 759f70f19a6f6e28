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
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from mtvideo.model.baselines import constant_velocity
from mtvideo.model.localizer import TimeEmbedding, encoder

RESIDUALS = ("none", "cv")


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

    def __post_init__(self) -> None:
        if self.residual not in RESIDUALS:
            raise ValueError(f"residual must be one of {RESIDUALS}, got {self.residual!r}")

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
        self.embed = nn.Linear(2, c.d_model)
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

    def position_embedding(self) -> torch.Tensor:
        """(obs + pred, d_model): time embedding on the even channels, agent on the odd ones."""
        T = self.config.obs_len + self.config.pred_len
        w = self.embed.weight
        pos = torch.zeros(T, self.config.d_model, dtype=w.dtype, device=w.device)
        pos[:, 0::2] = self.time_embedding(T)
        pos[:, 1::2] = self.agent_embedding(1).expand(T, -1)
        return pos

    def forward(self, obs_rel: torch.Tensor) -> torch.Tensor:
        c = self.config
        B, n_obs, _ = obs_rel.shape
        if n_obs != c.obs_len:
            raise ValueError(f"predictor expects {c.obs_len} observed steps, got {n_obs}")
        tokens = torch.cat([obs_rel, obs_rel[:, -1:].expand(B, c.pred_len, 2)], dim=1)
        h = self.embed(tokens.to(self.embed.weight.dtype))
        h = self.dropout(h + self.position_embedding().to(h.dtype))
        h = self.local_encoder(h) + h
        h = self.global_encoder(h) + h
        out = self.out(h[:, c.obs_len :].to(self.out.weight.dtype))
        if c.residual == "cv":
            out = out + constant_velocity(obs_rel.to(out.dtype), c.pred_len)
        return out
