"""Camera-aware localization: fuse the learned distance with the ground-plane position of the feet.

With a known camera pose, the ankles' pixel position fixes where a standing person touches the
ground: the ray through the ankles' midpoint meets Z = 0 at G, and the body centre lies half a body
height above it. That estimate is precise near the camera and for high cameras, and degrades with
distance as d² / (f·H) (d: ground distance, f: focal length, H: camera height) per pixel of error.
The network's distance comes with its own Laplace scale b. Both are combined along the network's
viewing ray by inverse-variance weighting (a Laplace of scale b has variance 2b²).
"""

from __future__ import annotations

import numpy as np

from mtvideo.camera import Camera

ANKLES = (15, 16)
#: ankle pixel error as a fraction of the person's pixel height (calibrated on the synthetic
#: detector model; see docs/model_card.md), and a floor in pixels
ANKLE_ERR_FRAC = 0.03
ANKLE_ERR_MIN_PX = 1.5
MIN_ANKLE_CONF = 0.3


def ground_distance(
    camera: Camera, keypoints: np.ndarray, body_height_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance camera → body centre from the feet, and its standard deviation (metres).

    Args:
        keypoints: (N, 17, 3) undistorted pixels + confidence.
        body_height_m: (N,) body heights (the model's box height estimate).

    Returns (N,) distances and (N,) sigmas; NaN where the ankles are not usable.
    """
    n = len(keypoints)
    return ground_distance_arrays(
        np.broadcast_to(camera.K, (n, 3, 3)),
        np.broadcast_to(camera.R_world_from_cam, (n, 3, 3)),
        np.broadcast_to(camera.center_world, (n, 3)),
        keypoints,
        body_height_m,
    )


def ground_distance_arrays(
    K: np.ndarray, R: np.ndarray, C: np.ndarray, keypoints: np.ndarray, body_height_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ground_distance` with a camera per row: K (N, 3, 3), R (N, 3, 3), C (N, 3)."""
    kps = np.asarray(keypoints, dtype=np.float64)
    n = len(kps)
    dist = np.full(n, np.nan)
    sigma = np.full(n, np.nan)
    if n == 0:
        return dist, sigma
    conf = kps[:, ANKLES, 2]
    w = np.where(conf >= MIN_ANKLE_CONF, conf, 0.0)
    usable = w.sum(axis=1) > 0
    foot_uv = (kps[:, ANKLES, :2] * w[..., None]).sum(axis=1) / np.maximum(w.sum(1), 1e-9)[:, None]
    pix = np.concatenate([foot_uv, np.ones((n, 1))], axis=1)
    rays = np.einsum("nij,nj->ni", np.linalg.inv(K), pix)
    rays = np.einsum("nij,nj->ni", R, rays)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    height_cam = C[:, 2]
    ok = usable & (rays[:, 2] < -1e-4) & (height_cam > 0)
    if not ok.any():
        return dist, sigma
    H = height_cam[ok]
    t = -H / rays[ok, 2]
    ground = C[ok, :2] + t[:, None] * rays[ok, :2]
    centre = np.c_[ground, 0.5 * np.asarray(body_height_m, dtype=np.float64)[ok]]
    dist[ok] = np.linalg.norm(centre - C[ok], axis=1)
    visible = kps[ok][:, :, 2] > 0
    ys = np.where(visible, kps[ok][:, :, 1], np.nan)
    with np.errstate(all="ignore"):
        height_px = np.nanmax(ys, axis=1) - np.nanmin(ys, axis=1)
    err_px = np.maximum(ANKLE_ERR_FRAC * np.nan_to_num(height_px), ANKLE_ERR_MIN_PX)
    d_ground = np.linalg.norm(ground - C[ok, :2], axis=1)
    f = 0.5 * (K[ok, 0, 0] + K[ok, 1, 1])
    # d(ground distance)/d(pixel) = (d² + H²) / (f H) for a ray that meets the ground
    sigma[ok] = err_px * (d_ground**2 + H**2) / (f * H)
    return dist, sigma


def fuse_distance(
    r_net: np.ndarray, b_net: np.ndarray, r_ground: np.ndarray, sigma_ground: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance fusion; returns the fused distance and its Laplace-equivalent scale b."""
    var_net = 2.0 * np.square(b_net)
    var_g = np.square(sigma_ground)
    ok = np.isfinite(r_ground) & np.isfinite(var_g) & (var_g > 0)
    r = np.array(r_net, dtype=np.float64, copy=True)
    b = np.array(b_net, dtype=np.float64, copy=True)
    if ok.any():
        wn = 1.0 / var_net[ok]
        wg = 1.0 / var_g[ok]
        r[ok] = (wn * r_net[ok] + wg * r_ground[ok]) / (wn + wg)
        b[ok] = np.sqrt(1.0 / (wn + wg) / 2.0)
    return r, b
