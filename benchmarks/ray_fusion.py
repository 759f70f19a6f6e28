"""The distance fusion along the network's viewing ray, a row of the results table.

With a known camera pose, the ray through the ankles' midpoint meets Z = 0 at G, and the body
centre lies half a body height above it. That estimate degrades with distance as d² / (f·H) (d:
ground distance, f: focal length, H: camera height) per pixel of error; it is combined with the
network's distance (Laplace scale b, variance 2b²) along the network's ray by inverse-variance
weighting. The pipeline places people by the feet instead (``mtvideo.pipeline.fusion``); this
module keeps the older rule so ``results.py`` can report it against the network alone.
"""

from __future__ import annotations

import numpy as np

from mtvideo.camera import meet_plane, pixel_rays
from mtvideo.pipeline.fusion import ANKLE_ERR_MIN_PX, ankle_midpoint

#: ankle pixel error as a fraction of the person's pixel height (calibrated on the synthetic
#: detector model; see docs/model_card.md); the floor in pixels is the pipeline's
ANKLE_ERR_FRAC = 0.03


def ground_distance_arrays(
    K: np.ndarray, R: np.ndarray, C: np.ndarray, keypoints: np.ndarray, body_height_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance camera → body centre from the feet, and its standard deviation (metres).

    Args:
        K, R, C: a camera per row, (N, 3, 3), (N, 3, 3) and (N, 3).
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
    foot_uv, usable = ankle_midpoint(kps)
    rays = pixel_rays(K, R, foot_uv)
    ground_all, hit = meet_plane(C, rays)
    ok = usable & hit
    if not ok.any():
        return dist, sigma
    H = C[ok, 2]
    ground = ground_all[ok]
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
