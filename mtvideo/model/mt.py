"""The combined model: localizer + predictor, with the inference API the pipeline uses.

mt = load_model(None)                      # the shipped weights, or a checkpoint path
loc = mt.localize(keypoints_px, K, lengths)  # (B, T, 17, 3) pixels -> Localization
future = mt.predict(obs_world_xy, sigma)   # (B, 4, 2) world metres [+ (B, 4) noise] -> (B, 6, 2)
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from mtvideo.model.baselines import MonoLocoMLP
from mtvideo.model.geometry import cam_to_world, normalize_keypoints
from mtvideo.model.kinds import kind_of
from mtvideo.model.localizer import decode


@dataclass(frozen=True, eq=False)
class Localization:
    """Per-step localization of B tracks of T steps (NumPy float32; NaN past a track's length).

    Attributes:
        xyz_cam: (B, T, 3) person centre in the camera frame, metres (x right, y down, z fwd).
        distance_m: (B, T) distance camera -> person, metres.
        sigma_m: (B, T) Laplace scale b of the distance, metres (the aleatoric uncertainty).
        box_size_m: (B, T, 3) estimated h, w, l, metres.
        alpha: (B, T) allocentric yaw, rad.
        valid: (B, T) bool, False past each track's length.
    """

    xyz_cam: np.ndarray
    distance_m: np.ndarray
    sigma_m: np.ndarray
    box_size_m: np.ndarray
    alpha: np.ndarray
    valid: np.ndarray

    def __post_init__(self) -> None:
        B, T = self.valid.shape
        for name, shape in (("xyz_cam", (B, T, 3)), ("distance_m", (B, T)), ("sigma_m", (B, T))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"Localization.{name} must have shape {shape}")


@contextlib.contextmanager
def _eval_mode(module: nn.Module | None):
    """Inference in eval mode, restoring the caller's modes after. A model that is already in
    eval mode (the usual case) is left alone."""
    training = [m for m in module.modules() if m.training] if module is not None else []
    if not training:
        yield
        return
    module.eval()
    try:
        yield
    finally:
        for m in training:
            m.training = True


def _as_tensor(a, dtype=torch.float32) -> torch.Tensor:
    if isinstance(a, torch.Tensor):
        return a.detach().to("cpu", dtype)
    return torch.as_tensor(np.asarray(a), dtype=dtype)


#: the paper's 2 Hz, the time base of checkpoints that do not record one
STEP_S = 0.5


class MonoTransmotion(nn.Module):
    """BEV localization from 2D poses followed by trajectory prediction."""

    def __init__(self, localizer: nn.Module, predictor: nn.Module) -> None:
        super().__init__()
        self.localizer = localizer
        self.predictor = predictor
        #: seconds between the model's steps (its time base, with ``obs_len`` and ``pred_len``);
        #: saved in and read from checkpoints
        self.step_s = STEP_S

    @property
    def localizer_kind(self) -> str:
        return kind_of("localizer", self.localizer)

    @property
    def predictor_kind(self) -> str:
        return kind_of("predictor", self.predictor)

    @property
    def obs_len(self) -> int:
        return self.predictor.config.obs_len

    @property
    def pred_len(self) -> int:
        return self.predictor.config.pred_len

    @property
    def device(self) -> torch.device:
        p = next(self.parameters(), None)
        return p.device if p is not None else torch.device("cpu")

    @property
    def precision(self) -> str:
        p = next(self.localizer.parameters(), None)
        return "bf16" if p is not None and p.dtype == torch.bfloat16 else "fp32"

    def set_precision(self, precision: str) -> MonoTransmotion:
        """``"fp32"`` (exact, for training) or ``"bf16"`` (inference only: 1.4-1.8x faster for
        16-64 tracks on CPUs with AMX, no faster for one). In bf16 the last layer of each module,
        attention and all coordinate arithmetic (anchoring at the last observed position,
        camera->world) stay float32."""
        if precision not in ("fp32", "bf16"):
            raise ValueError(f"precision must be 'fp32' or 'bf16', got {precision!r}")
        dtype = torch.bfloat16 if precision == "bf16" else torch.float32
        self.to(dtype)
        for last in (getattr(self.localizer, "head", None), getattr(self.predictor, "out", None)):
            if isinstance(last, nn.Sequential):
                last[-1].float()
            elif isinstance(last, nn.Module):
                last.float()
        if isinstance(self.localizer, MonoLocoMLP):
            self.localizer.out.float()
        return self

    # -- differentiable pieces (training) --------------------------------------------------

    def inputs(self, keypoints_px: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
        """(B, T, 17, 3) pixels, K (B, 3, 3) -> (B, T, 34) normalised localizer input."""
        return normalize_keypoints(keypoints_px, K[:, None], self.localizer.config.zero_missing)

    def localize_world(self, x, valid, R_world_from_cam, cam_center):
        """Raw outputs (B, T, 9) and world positions (B, T, 3), differentiable."""
        raw = self.localizer(x, valid)
        world = cam_to_world(decode(raw).xyz_cam, R_world_from_cam, cam_center)
        return raw, world

    def predict_relative(
        self, obs_world_xy: torch.Tensor, _predictor=None, sigma: torch.Tensor | None = None
    ) -> torch.Tensor:
        """(B, obs, 2) world -> (B, pred, 2) world; relative to the last observed step inside.
        ``sigma`` (B, obs): each step's position noise, for a predictor that reads it."""
        predictor = self.predictor if _predictor is None else _predictor
        anchor = obs_world_xy[:, -1:]
        if getattr(predictor, "takes_noise", False):
            out = predictor(obs_world_xy - anchor, sigma)
        else:
            out = predictor(obs_world_xy - anchor)
        return out.to(anchor.dtype) + anchor

    def localize_raw(self, x: torch.Tensor, valid: torch.Tensor, _localizer=None) -> torch.Tensor:
        """Causal raw outputs for sequences of any length (sliding window past ``seq_len``)."""
        L = self.localizer.config.seq_len
        B, T, _ = x.shape
        localizer = self.localizer if _localizer is None else _localizer
        if L <= 0 or T <= L:
            return localizer(x, valid)
        head = localizer(x[:, :L], valid[:, :L])
        # windows ending at t = L..T-1, each of length L; keep each window's last frame
        xw = x.unfold(1, L, 1)[:, 1:].permute(0, 1, 3, 2).reshape(-1, L, x.shape[-1])
        vw = valid.unfold(1, L, 1)[:, 1:].reshape(-1, L)
        tail = localizer(xw, vw)[:, -1].reshape(B, T - L, -1)
        return torch.cat([head, tail], 1)

    # -- inference API ------------------------------------------------------------------------

    def localize(self, keypoints_px, K, lengths=None) -> Localization:
        """Localize B tracks: keypoints (B, T, 17, 3) pixels + confidence, K (B, 3, 3) or (3, 3),
        lengths (B,) valid steps per track (None: all T). Causal: step t uses steps <= t."""
        kps = _as_tensor(keypoints_px)
        if kps.ndim != 4 or kps.shape[2:] != (17, 3):
            raise ValueError(f"keypoints must have shape (B, T, 17, 3), got {tuple(kps.shape)}")
        B, T = kps.shape[:2]
        Kt = _as_tensor(K)
        if Kt.shape == (3, 3):
            Kt = Kt.expand(B, 3, 3)
        if Kt.shape != (B, 3, 3):
            raise ValueError(f"K must have shape (3, 3) or ({B}, 3, 3), got {tuple(Kt.shape)}")
        if lengths is None:
            valid = torch.ones(B, T, dtype=torch.bool)
        else:
            n = _as_tensor(lengths, torch.int64).reshape(B)
            valid = torch.arange(T)[None] < n[:, None]
        dev = self.device
        run = self.localizer
        with torch.inference_mode(), _eval_mode(run):
            kps = torch.nan_to_num(kps) * valid[..., None, None]
            x = self.inputs(kps.to(dev), Kt.to(dev))
            d = decode(self.localize_raw(x, valid.to(dev), run))
            nan = torch.tensor(float("nan"))

            def out(t: torch.Tensor) -> np.ndarray:
                m = valid.reshape(valid.shape + (1,) * (t.dim() - 2))
                return torch.where(m, t.float().cpu(), nan).numpy()

            return Localization(
                xyz_cam=out(d.xyz_cam),
                distance_m=out(torch.abs(d.r)),
                sigma_m=out(d.sigma_m),
                box_size_m=out(d.box_size),
                alpha=out(d.alpha),
                valid=valid.numpy(),
            )

    def predict(self, obs_world_xy, sigma=None) -> np.ndarray:
        """Future world XY (B, pred, 2) from the observed (B, obs, 2); NaN rows stay NaN.

        ``sigma`` (B, obs) or (B,): the observed positions' noise, metres per axis (the standard
        deviation of each coordinate's error); None means exact positions. Predictors that do
        not read it (the released architecture, the rule baselines) ignore it."""
        obs = _as_tensor(obs_world_xy)
        if obs.ndim != 3 or obs.shape[1:] != (self.obs_len, 2):
            raise ValueError(
                f"obs_world_xy must have shape (B, {self.obs_len}, 2), got {tuple(obs.shape)}"
            )
        s = None
        if sigma is not None:
            s = _as_tensor(sigma)
            if s.ndim == 1:
                s = s[:, None].expand(-1, self.obs_len)
            if s.shape != obs.shape[:2]:
                want = tuple(obs.shape[:2])
                raise ValueError(f"sigma must have shape {want}, got {tuple(s.shape)}")
            s = torch.nan_to_num(s, nan=0.0).clamp_min(0.0).to(self.device)
        run = self.predictor
        with torch.inference_mode(), _eval_mode(run):
            out = self.predict_relative(obs.to(self.device), run, s)
            return out.float().cpu().numpy()
