"""The sequential BEV localizer of MonoTransmotion (paper section III-B.2).

Per frame the 34 normalised keypoint coordinates are embedded (Linear 34->256), a learned time
embedding is added, a post-LN Transformer encoder (3 layers, 2 heads, feed-forward 2048,
dropout 0.1) runs over the frames with a residual around it, and a per-frame MLP head
(256->1024->1024->9) outputs

    ``[theta, psi, r, s, h_n, w_n, l_n, sin(alpha), cos(alpha)]``

with ``s = log(b / r)`` (b the Laplace scale of the distance), box size normalised as
``(h - 1.72) / 0.1`` etc. and ``alpha`` the allocentric yaw.

Unlike the released code, attention is causal by default: frame t attends to frames <= t only,
in training as at inference, so an estimate never depends on future frames and training matches
the online use. Frames that are missing (``valid`` False) are hidden from every other frame.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from mtvideo.model.geometry import BOX_MEAN, BOX_STD, spherical_to_cam

N_OUT = 9


@dataclass(frozen=True)
class LocalizerConfig:
    """Architecture of :class:`Localizer` (defaults: the released ``localization.yaml``)."""

    seq_len: int = 10
    d_model: int = 256
    n_heads: int = 2
    n_layers: int = 3
    dim_feedforward: int = 2048
    head_hidden: int = 1024
    dropout: float = 0.1
    causal: bool = True
    zero_missing: bool = True

    def to_dict(self) -> dict:
        return asdict(self)


class TimeEmbedding(nn.Module):
    """Learned per-step embedding with the released code's ``max_norm=1`` renormalisation.

    ``nn.Embedding(max_norm=...)`` rescales its weight in place on every lookup; here the same
    rescaling is applied functionally, so the forward result is identical without mutating the
    parameter (which matters under ``torch.inference_mode``).
    """

    def __init__(self, n: int, dim: int, max_norm: float = 1.0) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.randn(n, dim))
        self.max_norm = max_norm

    def forward(self, length: int) -> torch.Tensor:
        w = self.weight[:length]
        norm = torch.linalg.vector_norm(w, dim=-1, keepdim=True)
        scale = torch.where(
            norm > self.max_norm, self.max_norm / (norm + 1e-7), torch.ones_like(norm)
        )
        return w * scale


def encoder(d_model: int, n_heads: int, n_layers: int, dim_ff: int, dropout: float):
    """Post-LN ReLU Transformer encoder, batch first (state_dict keys ``layers.i.*``)."""
    layer = nn.TransformerEncoderLayer(
        d_model=d_model,
        nhead=n_heads,
        dim_feedforward=dim_ff,
        dropout=dropout,
        activation="relu",
        batch_first=True,
        norm_first=False,
    )
    return nn.TransformerEncoder(layer, num_layers=n_layers, enable_nested_tensor=False)


def attention_blocked(valid: torch.Tensor, causal: bool) -> torch.Tensor:
    """Boolean mask (B, T, T), True where query t may NOT attend to key k.

    A key is hidden if it is a missing frame or (``causal``) later than the query. Each frame
    always sees itself, so a row is never fully masked (which would give NaN).
    """
    B, T = valid.shape
    allowed = valid[:, None, :].expand(B, T, T)
    if causal:
        tri = torch.ones(T, T, dtype=torch.bool, device=valid.device).tril()
        allowed = allowed & tri
    eye = torch.eye(T, dtype=torch.bool, device=valid.device)
    return ~(allowed | eye)


class Localizer(nn.Module):
    """Keypoint sequence -> per-frame spherical position, uncertainty, box size and yaw."""

    def __init__(self, config: LocalizerConfig | None = None) -> None:
        super().__init__()
        self.config = config or LocalizerConfig()
        c = self.config
        self.embed = nn.Linear(34, c.d_model)
        self.time_embedding = TimeEmbedding(c.seq_len, c.d_model)
        self.dropout = nn.Dropout(c.dropout)
        self.encoder = encoder(c.d_model, c.n_heads, c.n_layers, c.dim_feedforward, c.dropout)
        self.head = nn.Sequential(
            nn.Linear(c.d_model, c.head_hidden),
            nn.ReLU(),
            nn.Linear(c.head_hidden, c.head_hidden),
            nn.ReLU(),
            nn.Linear(c.head_hidden, N_OUT),
        )

    def forward(self, x: torch.Tensor, valid: torch.Tensor | None = None) -> torch.Tensor:
        """x (B, T, 34) normalised keypoints, valid (B, T) bool -> raw outputs (B, T, 9)."""
        B, T, _ = x.shape
        if self.config.seq_len < T:
            raise ValueError(
                f"sequence of {T} frames, the localizer takes at most {self.config.seq_len}"
            )
        if valid is None:
            valid = torch.ones(B, T, dtype=torch.bool, device=x.device)
        h = self.embed(x.to(self.embed.weight.dtype)) + self.time_embedding(T)
        h = self.dropout(h)
        blocked = attention_blocked(valid, self.config.causal)
        mask = blocked.repeat_interleave(self.config.n_heads, dim=0)
        out = self.encoder(h, mask=mask) + h
        last = self.head[-1]  # kept in float32 under bf16 inference: metres need the mantissa
        return last(self.head[:-1](out).to(last.weight.dtype))


@dataclass
class Decoded:
    """Raw localizer outputs turned into physical quantities (all (B, T) unless noted)."""

    theta: torch.Tensor
    psi: torch.Tensor
    r: torch.Tensor
    s: torch.Tensor
    xyz_cam: torch.Tensor  # (B, T, 3) metres
    sigma_m: torch.Tensor  # Laplace scale b = r * exp(s), metres
    box_size: torch.Tensor  # (B, T, 3) h, w, l metres
    alpha: torch.Tensor  # allocentric yaw, rad


def decode(raw: torch.Tensor) -> Decoded:
    """Split and convert the (..., 9) raw output."""
    theta, psi, r, s = raw[..., 0], raw[..., 1], raw[..., 2], raw[..., 3]
    mean = torch.tensor(BOX_MEAN, dtype=raw.dtype, device=raw.device)
    box = raw[..., 4:7] * BOX_STD + mean
    return Decoded(
        theta=theta,
        psi=psi,
        r=r,
        s=s,
        xyz_cam=spherical_to_cam(theta, psi, r),
        sigma_m=torch.abs(r) * torch.exp(s),
        box_size=box,
        alpha=torch.atan2(raw[..., 7], raw[..., 8]),
    )
