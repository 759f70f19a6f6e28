"""Lean inference for the transformer localizer and predictor.

Computes the eval-mode forward of :class:`~mtvideo.model.localizer.Localizer` and
:class:`~mtvideo.model.predictor.Predictor` from the same weights (equal to float32 rounding),
in less time on the CPU. Why it is faster at the pipeline's batch sizes (1 to 64 tracks of 4
to 10 steps):

* ``nn.TransformerEncoderLayer`` checks its arguments, builds masks and reshapes through
  many small ops on every call; here a layer is 4 matrix products, one attention call and 2
  layer norms on a flat (B*T, d) tensor.
* In bfloat16 every weight is packed once into oneDNN's blocked layout, so the AMX / AVX-512
  kernels do not re-pack it on each call (about 1.3x on the matrix products alone).

An engine is a snapshot of the weights: :func:`engine_for` rebuilds it whenever a parameter
changes (training step, ``load_state_dict``, precision change), detected through the
parameters' identities, versions and dtypes.
"""

from __future__ import annotations

import functools
import weakref

import torch
import torch.nn.functional as F
from torch import nn

from mtvideo.model.baselines import constant_velocity
from mtvideo.model.localizer import Localizer, attention_blocked
from mtvideo.model.predictor import Predictor


@functools.cache
def _can_pack() -> bool:
    """Whether this torch build has the oneDNN linear ops used for packed bfloat16 weights."""
    try:
        w = torch.zeros(8, 8, dtype=torch.bfloat16)
        packed = torch.ops.mkldnn._reorder_linear_weight(w, None)
        torch.ops.mkldnn._linear_pointwise(w, packed, None, "none", [], "")
    except (AttributeError, RuntimeError, NotImplementedError):
        return False
    return True


class _Linear:
    """``y = act(x W^T + b)`` in the dtype of the source layer's weight."""

    def __init__(self, weight: torch.Tensor, bias: torch.Tensor, relu: bool = False) -> None:
        self.dtype = weight.dtype
        self.weight = weight.detach().contiguous()
        self.bias = bias.detach().contiguous()
        self.relu = relu
        self.packed = None
        if self.dtype == torch.bfloat16 and self.weight.device.type == "cpu" and _can_pack():
            self.packed = torch.ops.mkldnn._reorder_linear_weight(self.weight, None)

    @classmethod
    def of(cls, layer: nn.Linear, relu: bool = False) -> _Linear:
        return cls(layer.weight, layer.bias, relu)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        x = x.to(self.dtype)
        if self.packed is not None:
            act = "relu" if self.relu else "none"
            return torch.ops.mkldnn._linear_pointwise(x, self.packed, self.bias, act, [], "")
        y = F.linear(x, self.weight, self.bias)
        return F.relu_(y) if self.relu else y


class _EncoderLayer:
    """Eval-mode post-LN ReLU ``nn.TransformerEncoderLayer`` on a flat (B*T, d) input."""

    def __init__(self, layer: nn.TransformerEncoderLayer) -> None:
        attn = layer.self_attn
        if layer.norm_first or not attn.batch_first or attn.in_proj_weight is None:
            raise ValueError("lean inference takes post-LN, batch-first, packed-projection layers")
        if layer.activation_relu_or_gelu != 1:
            raise ValueError("lean inference takes ReLU encoder layers")
        self.d = attn.embed_dim
        self.heads = attn.num_heads
        self.qkv = _Linear(attn.in_proj_weight, attn.in_proj_bias)
        self.out = _Linear.of(attn.out_proj)
        self.ff1 = _Linear.of(layer.linear1, relu=True)
        self.ff2 = _Linear.of(layer.linear2)
        self.norm1 = (layer.norm1.weight.detach(), layer.norm1.bias.detach(), layer.norm1.eps)
        self.norm2 = (layer.norm2.weight.detach(), layer.norm2.bias.detach(), layer.norm2.eps)

    def __call__(self, x: torch.Tensor, B: int, T: int, allowed: torch.Tensor | None):
        # attention in float32 also under bfloat16: on a few tokens the CPU's bfloat16
        # attention kernel is 2x slower than float32 (and less exact)
        qkv = self.qkv(x).float().view(B, T, 3, self.heads, self.d // self.heads)
        qkv = qkv.permute(2, 0, 3, 1, 4)
        a = F.scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], attn_mask=allowed)
        a = a.transpose(1, 2).reshape(B * T, self.d)
        w, b, eps = self.norm1
        x = F.layer_norm(x + self.out(a), (self.d,), w, b, eps)
        w, b, eps = self.norm2
        return F.layer_norm(x + self.ff2(self.ff1(x)), (self.d,), w, b, eps)


def _run(layers: list[_EncoderLayer], h: torch.Tensor, B: int, T: int, allowed) -> torch.Tensor:
    """An ``nn.TransformerEncoder`` (no final norm) plus the residual around it."""
    out = h
    for layer in layers:
        out = layer(out, B, T, allowed)
    return out + h


class LeanLocalizer:
    """Eval-mode :meth:`Localizer.forward`: (B, T, 34), valid (B, T) -> raw (B, T, 9)."""

    def __init__(self, localizer: Localizer) -> None:
        if localizer.encoder.norm is not None:
            raise ValueError("lean inference takes encoders without a final norm")
        self.config = localizer.config
        self.embed = _Linear.of(localizer.embed)
        with torch.no_grad():
            self.time = localizer.time_embedding(self.config.seq_len).detach().clone()
        self.layers = [_EncoderLayer(layer) for layer in localizer.encoder.layers]
        h0, h1, last = localizer.head[0], localizer.head[2], localizer.head[4]
        self.head = [_Linear.of(h0, relu=True), _Linear.of(h1, relu=True), _Linear.of(last)]
        self._causal = torch.ones(self.config.seq_len, self.config.seq_len, dtype=torch.bool).tril()

    def __call__(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        B, T, _ = x.shape
        if self.config.seq_len < T:
            raise ValueError(
                f"sequence of {T} frames, the localizer takes at most {self.config.seq_len}"
            )
        h = self.embed(x.reshape(B * T, -1)).view(B, T, -1) + self.time[:T].to(self.embed.dtype)
        if bool(valid.all()):
            allowed = self._causal[:T, :T] if self.config.causal else None
        else:
            allowed = ~attention_blocked(valid, self.config.causal)[:, None]
        out = _run(self.layers, h.reshape(B * T, -1), B, T, allowed)
        for layer in self.head:
            out = layer(out)
        return out.view(B, T, -1)


class LeanPredictor:
    """Eval-mode :meth:`Predictor.forward`: relative observed (B, obs, 2) -> (B, pred, 2)."""

    def __init__(self, predictor: Predictor) -> None:
        self.config = predictor.config
        self.embed = _Linear.of(predictor.embed)
        with torch.no_grad():
            self.pos = predictor.position_embedding()
        self.local = [_EncoderLayer(layer) for layer in predictor.local_encoder.layers]
        self.global_ = [_EncoderLayer(layer) for layer in predictor.global_encoder.layers]
        self.out = _Linear.of(predictor.out)

    def __call__(self, obs_rel: torch.Tensor) -> torch.Tensor:
        c = self.config
        B, n_obs, _ = obs_rel.shape
        if n_obs != c.obs_len:
            raise ValueError(f"predictor expects {c.obs_len} observed steps, got {n_obs}")
        T = c.obs_len + c.pred_len
        tokens = torch.cat([obs_rel, obs_rel[:, -1:].expand(B, c.pred_len, 2)], dim=1)
        h = (self.embed(tokens.reshape(B * T, 2)).view(B, T, -1) + self.pos).reshape(B * T, -1)
        h = _run(self.local, h, B, T, None)
        h = _run(self.global_, h, B, T, None)
        out = self.out(h.view(B, T, -1)[:, c.obs_len :].reshape(B * c.pred_len, -1))
        out = out.view(B, c.pred_len, 2)
        if c.residual == "cv":
            out = out + constant_velocity(obs_rel.to(out.dtype), c.pred_len)
        return out


_ENGINES = {Localizer: LeanLocalizer, Predictor: LeanPredictor}
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def submodules(module: nn.Module) -> list[nn.Module]:
    """``list(module.modules())`` at a fraction of the cost (no name strings, no generators):
    run twice per inference call, the generic walk cost more than a 1-track forward pass."""
    out, stack, seen = [], [module], set()
    while stack:
        m = stack.pop()
        if id(m) in seen:
            continue
        seen.add(id(m))
        out.append(m)
        stack.extend(c for c in m._modules.values() if c is not None)
    return out


def _weights_key(module: nn.Module) -> tuple:
    return tuple(
        (id(p), p._version, p.dtype, p.device)
        for m in submodules(module)
        for p in m._parameters.values()
        if p is not None
    )


def engine_for(module: nn.Module):
    """The lean engine of ``module`` (cached, rebuilt when its weights change), or None for
    modules without one (the MonoLoco, constant-velocity and Kalman baselines) and off the CPU."""
    kind = _ENGINES.get(type(module))
    if kind is None or next(module.parameters()).device.type != "cpu":
        return None
    key = _weights_key(module)
    cached = _CACHE.get(module)
    if cached is not None and cached[0] == key:
        return cached[1]
    with torch.inference_mode(False), torch.no_grad():
        engine = kind(module)
    _CACHE[module] = (key, engine)
    return engine
