"""Detector realism: what a 2D pose estimator makes of a perfectly projected skeleton.

Per keypoint ``k`` of a person ``h_px`` pixels tall (``f·H/z``):

* confidence ``c = c_max[k] · g_k(h_px) · vis_k · q + N(0, conf_noise)``, with the size response
  ``g_k(h) = 1 / (1 + (h50[k] / h)^2)``, a per-person quality ``q`` (log-normal) and the
  visibility ``vis_k`` from self-occlusion (the far side of the body and the face seen from
  behind) and occlusion by other people or objects (a band over part of the box);
* the image border: keypoints up to ``border_margin · h_px`` outside the frame are still reported
  (as OpenPifpaf does on KITTI) with confidence × ``border_conf_factor``; farther out, missing;
* a keypoint with ``c < missing_threshold`` is missing (x = y = c = 0);
* position noise ``N(0, σ)``, ``σ = (noise_rel · w[k] · h_px + noise_abs_px) · (1 + low_conf_gain
  · (1 − c))`` with ``w`` the relative COCO OKS sigmas, plus rare outliers (``outlier_prob``,
  ``outlier_scale × σ``);
* a skeleton-level error per frame: all keypoints scaled about their centre by
  ``exp(N(0, scale_jitter))`` and shifted by ``N(0, shift_rel · h_px)``;
* left/right swaps of all pairs, the arms or the legs with probability ``swap_prob`` (more when
  seen from behind);
* a person is detected (``valid``) when ``h_px`` is large enough (a logistic ramp around
  ``min_height_px``), at least ``min_keypoints`` keypoints remain and they are not mostly occluded.

The defaults are calibrated against real OpenPifpaf keypoints on KITTI and YOLO11n-pose keypoints on
the campus clip; see ``docs/synth.md`` and ``scripts/calibrate_noise.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.pose.types import N_KEYPOINTS, Keypoint
from mtvideo.synth.skeleton import FLIP_INDEX, LEFT, RIGHT

# COCO OKS per-keypoint sigmas (annotation spread relative to object scale).
OKS_SIGMAS = np.array([0.026, 0.025, 0.025, 0.035, 0.035, 0.079, 0.079, 0.072, 0.072,
                       0.062, 0.062, 0.107, 0.107, 0.087, 0.087, 0.089, 0.089])  # fmt: skip
FACE = np.isin(np.arange(N_KEYPOINTS), [Keypoint.NOSE, Keypoint.LEFT_EYE, Keypoint.RIGHT_EYE])
ARMS = np.isin(
    np.arange(N_KEYPOINTS), [k for k in Keypoint if k.name.endswith(("SHOULDER", "ELBOW", "WRIST"))]
)
LEGS = np.isin(
    np.arange(N_KEYPOINTS), [k for k in Keypoint if k.name.endswith(("HIP", "KNEE", "ANKLE"))]
)


# Per-keypoint defaults (COCO order), calibrated in docs/synth.md.
C_MAX = (1.0, 0.968, 0.968, 0.604, 0.604, 0.984, 0.984, 0.843, 0.843, 0.685, 0.685,
         0.946, 0.946, 0.834, 0.834, 0.921, 0.921)  # fmt: skip
H50_PX = (129.6, 138.2, 138.2, 50.0, 50.0, 36.0, 36.0, 50.4, 50.4, 64.8, 64.8,
          38.0, 38.0, 43.2, 43.2, 58.8, 58.8)  # fmt: skip
SELF_OCCLUSION = (0.0, 0.4, 0.4, 0.75, 0.75, 0.3, 0.3, 0.55, 0.55, 0.6, 0.6,
                  0.15, 0.15, 0.15, 0.15, 0.2, 0.2)  # fmt: skip


@dataclass(frozen=True)
class NoiseModel:
    """Parameters of the detector model (see the module docstring)."""

    # confidence: c_max per keypoint, half-response pixel height h50 per keypoint
    c_max: tuple[float, ...] = C_MAX
    h50: tuple[float, ...] = H50_PX
    quality_sigma: float = 0.3
    conf_noise: float = 0.2
    missing_threshold: float = 0.15
    # how much of a keypoint's visibility its side of the body loses when turned away
    self_occlusion: tuple[float, ...] = SELF_OCCLUSION
    face_back_floor: float = 0.64
    border_margin: float = 0.12
    border_conf_factor: float = 0.6
    occluder_prob: float = 0.08  # KITTI fit: 0.03 (see docs)
    # position noise
    noise_rel: float = 0.0024
    noise_abs_px: float = 0.15
    low_conf_gain: float = 0.0
    scale_jitter: float = 0.0265
    shift_rel: float = 0.004
    outlier_prob: float = 0.01
    outlier_scale: float = 4.0
    swap_prob: float = 0.02
    swap_prob_back: float = 0.06
    # detection
    min_height_px: float = 18.0
    min_keypoints: int = 5
    base_miss_prob: float = 0.01

    def __post_init__(self) -> None:
        for name in ("c_max", "h50", "self_occlusion"):
            if len(getattr(self, name)) != N_KEYPOINTS:
                raise ValueError(f"NoiseModel.{name} needs {N_KEYPOINTS} values")


def apply_detector(
    rng: np.random.Generator,
    uv: np.ndarray,
    depth: np.ndarray,
    h_px: np.ndarray,
    image_size: np.ndarray,
    to_cam_body: np.ndarray,
    model: NoiseModel | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Noisy detections from exact projections.

    Args:
        uv: (N, T, 17, 2) exact pixel positions; depth: (N, T, 17) camera z of each keypoint.
        h_px: (N, T) person height in pixels (f·H/z of the centre).
        image_size: (N, 2) width, height.
        to_cam_body: (N, T, 2) horizontal unit direction from the person to the camera in the
            person's body frame (x forward, y left).
        model: noise parameters (default :class:`NoiseModel`).

    Returns:
        keypoints (N, T, 17, 3) x, y, confidence (0 = missing, x = y = 0) and detected (N, T).
    """
    m = model or NoiseModel()
    n, t = h_px.shape
    shape = (n, t, N_KEYPOINTS)
    hp = np.maximum(h_px, 1.0)[..., None]
    g = 1.0 / (1.0 + (np.asarray(m.h50) / hp) ** 2)
    # self-occlusion: far side of the body, and the face from behind
    s_left = to_cam_body[..., 1][..., None]
    s_fwd = to_cam_body[..., 0][..., None]
    occ = np.asarray(m.self_occlusion)
    vis = 1.0 - occ * (LEFT * np.maximum(-s_left, 0) + RIGHT * np.maximum(s_left, 0))
    face_vis = np.clip((s_fwd + 0.35) / 0.7, m.face_back_floor, 1.0)
    vis = np.where(FACE, vis * face_vis, vis)
    # occlusion by another person / object: a band over part of the box
    occluded = _occluder_mask(rng, uv, n, t, m.occluder_prob)
    vis = np.where(occluded, vis * rng.uniform(0.0, 0.35, shape), vis)
    quality = np.exp(rng.normal(0.0, m.quality_sigma, (n, 1, 1)) - m.quality_sigma**2 / 2)
    conf = np.asarray(m.c_max) * g * vis * quality + rng.normal(0.0, m.conf_noise, shape)
    conf = np.clip(conf, 0.0, 1.0)
    # position noise, larger for small and uncertain keypoints; rare outliers
    wk = OKS_SIGMAS / OKS_SIGMAS[5]
    sigma = (m.noise_rel * wk * hp + m.noise_abs_px) * (1.0 + m.low_conf_gain * (1.0 - conf))
    sigma = np.where(rng.random(shape) < m.outlier_prob, sigma * m.outlier_scale, sigma)
    xy = uv + sigma[..., None] * rng.standard_normal((*shape, 2))
    # per-frame skeleton-level error: the whole pose shifted and scaled about its centre
    centre = uv.mean(axis=2, keepdims=True)
    scale = np.exp(rng.normal(0.0, m.scale_jitter, (n, t, 1, 1)))
    shift = rng.normal(0.0, 1.0, (n, t, 1, 2)) * m.shift_rel * hp[..., None]
    xy = centre + scale * (xy - centre) + shift
    # the image border: a detector extrapolates a little beyond the frame, with less confidence
    w, h = image_size[:, 0, None, None], image_size[:, 1, None, None]
    inside = (xy[..., 0] >= 0) & (xy[..., 0] < w) & (xy[..., 1] >= 0) & (xy[..., 1] < h)
    mg = m.border_margin * hp
    near = (xy[..., 0] >= -mg) & (xy[..., 0] < w + mg) & (xy[..., 1] >= -mg) & (xy[..., 1] < h + mg)
    conf = np.where(inside, conf, conf * m.border_conf_factor)
    present = near & (depth > 0.1) & (conf >= m.missing_threshold)
    kps = np.concatenate([xy, conf[..., None]], -1)
    # left/right swaps
    back = np.maximum(-s_fwd[..., 0], 0.0)
    swap = rng.random((n, t)) < m.swap_prob + m.swap_prob_back * back
    what = rng.random((n, t))
    parts = np.where((what < 0.5)[..., None], True, np.where((what < 0.8)[..., None], LEGS, ARMS))
    flip_sel = swap[..., None] & parts & (np.arange(N_KEYPOINTS) != FLIP_INDEX)
    flipped = kps[:, :, FLIP_INDEX]
    present = np.where(flip_sel, present[:, :, FLIP_INDEX], present)
    kps = np.where(flip_sel[..., None], flipped, kps)
    # detection
    n_kp = present.sum(-1)
    det_p = (1.0 - m.base_miss_prob) / (1.0 + np.exp(-(h_px - m.min_height_px) / 3.0))
    mostly_hidden = occluded.mean(-1) > 0.8
    detected = (rng.random((n, t)) < det_p) & (n_kp >= m.min_keypoints) & ~mostly_hidden
    keep = present & detected[..., None]
    kps = np.where(keep[..., None], kps, 0.0)
    return kps.astype(np.float32), detected


def _occluder_mask(
    rng: np.random.Generator, uv: np.ndarray, n: int, t: int, prob: float
) -> np.ndarray:
    """(N, T, 17) True where an occluder covers the keypoint: a vertical band entering the box
    from the left or the right (another pedestrian) or a horizontal band from the bottom (a car,
    a bench). A sequence has an occluder with ``prob``; it lasts a random run of steps."""
    has = rng.random(n) < prob
    start = rng.integers(0, t, n)
    length = rng.integers(1, t + 1, n)
    tt = np.arange(t)[None, :]
    active = has[:, None] & (tt >= start[:, None]) & (tt < start[:, None] + length[:, None])
    lo = uv.min(axis=2)  # (N, T, 2) box of the projected skeleton
    hi = uv.max(axis=2)
    size = np.maximum(hi - lo, 1e-6)
    rel = (uv - lo[:, :, None]) / size[:, :, None]  # (N, T, 17, 2) in [0, 1]
    kind = rng.integers(0, 3, n)[:, None, None]  # 0 from left, 1 from right, 2 from bottom
    frac = rng.uniform(0.2, 0.9, n)[:, None, None]
    cover = np.where(
        kind == 0,
        rel[..., 0] < frac,
        np.where(kind == 1, rel[..., 0] > 1 - frac, rel[..., 1] > 1 - frac * 0.7),
    )
    return active[..., None] & cover
