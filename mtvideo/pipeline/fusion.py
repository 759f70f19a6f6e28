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
    kps = np.asarray(keypoints, dtype=np.float64)
    n = len(kps)
    dist = np.full(n, np.nan)
    sigma = np.full(n, np.nan)
    if n == 0:
        return dist, sigma
    conf = kps[:, ANKLES, 2]
    usable = (conf >= MIN_ANKLE_CONF).any(axis=1)
    w = np.where(conf >= MIN_ANKLE_CONF, conf, 0.0)
    wsum = np.maximum(w.sum(axis=1, keepdims=True), 1e-9)
    foot_uv = (kps[:, ANKLES, :2] * w[..., None]).sum(axis=1) / wsum
    # the camera model undistorts; keypoints here are already undistorted
    rays = (np.c_[foot_uv, np.ones(n)] @ np.linalg.inv(camera.K).T) @ camera.R_world_from_cam.T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    down = rays[:, 2] < -1e-4
    ok = usable & down
    if not ok.any():
        return dist, sigma
    H = camera.center_world[2]
    t = -H / rays[ok, 2]
    ground = camera.center_world[:2] + t[:, None] * rays[ok, :2]
    centre = np.c_[ground, 0.5 * np.asarray(body_height_m, dtype=np.float64)[ok]]
    dist[ok] = np.linalg.norm(centre - camera.center_world, axis=1)
    visible = kps[ok][:, :, 2] > 0
    ys = np.where(visible, kps[ok][:, :, 1], np.nan)
    height_px = np.nanmax(ys, axis=1) - np.nanmin(ys, axis=1)
    err_px = np.maximum(ANKLE_ERR_FRAC * np.nan_to_num(height_px), ANKLE_ERR_MIN_PX)
    d_ground = np.linalg.norm(ground - camera.center_world[:2], axis=1)
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    # d(ground distance)/d(pixel) = (d² + H²) / (f H) for a ray hitting the ground
    sigma[ok] = err_px * (d_ground**2 + H**2) / (f * max(H, 1e-3))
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
