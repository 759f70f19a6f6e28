"""Camera-aware localization: the ground position of a person from the feet, fused with the network.

:func:`ground_position` is the geometric ground localization: the whole ground position from the
feet (ankles at their height above the ground, and the box's bottom edge), with a Laplace scale b
that grows with distance; :func:`fuse_ground` combines it with the network's position. The older
fusion along the network's viewing ray, which the results table still reports as a row, lives in
``benchmarks/ray_fusion.py``. Measured in docs/evaluation.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.camera import Camera
from mtvideo.pose.types import Keypoint

ANKLES = (Keypoint.LEFT_ANKLE, Keypoint.RIGHT_ANKLE)
#: the floor of the feet's pixel error
ANKLE_ERR_MIN_PX = 1.5
MIN_ANKLE_CONF = 0.3


def ankle_midpoint(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The confidence-weighted midpoint (N, 2) of the ankles seen with at least
    ``MIN_ANKLE_CONF``, and (N,) whether any was."""
    conf = keypoints[:, ANKLES, 2]
    w = np.where(conf >= MIN_ANKLE_CONF, conf, 0.0)
    total = w.sum(axis=1)
    uv = (keypoints[:, ANKLES, :2] * w[..., None]).sum(axis=1) / np.maximum(total, 1e-9)[:, None]
    return uv, total > 0


# -- ground position from the feet (the whole position, not a distance along another ray) ------

#: height of the ankle keypoints above the ground (metres): the ankle ray meets Z = this
ANKLE_HEIGHT_M = 0.1
#: a box whose bottom edge is this close to the lower image edge is cut: its feet are not seen
BOX_EDGE_MARGIN_PX = 2.0
#: the feet's vertical pixel error as a fraction of the box height, and the ground-contact
#: ambiguity (metres, one standard deviation: where between a walker's feet the "position" lies);
#: fitted on the simulator's detector model so that half of the ankle estimates' errors lie within
#: b ln 2 (0.50-0.55 in each distance bin 0-10-20-30-40 m; benchmarks/ground.py --synth)
FEET_ERR_FRAC = 0.035
CONTACT_STD_M = 0.15
#: weight of the box's bottom centre (at Z = 0) against the ankles (at Z = ANKLE_HEIGHT_M)
BOX_WEIGHT = 0.5
#: a Gaussian along-ray error of standard deviation s has median |e| = 0.674 s; the Laplace scale
#: whose |e| median (b ln 2) matches it is b = 0.674 / ln 2 · s
LAPLACE_B_PER_STD = 0.6745 / np.log(2.0)


#: the shipped localizer's b is overconfident for the ground position: this factor makes half of
#: its BEV errors on KITTI train.json (through the 0.15 keypoint rule) lie within b ln 2 (fitted
#: there: median(e / b) / ln 2 = 1.16 in-sample, 1.12 out of fold for the LK recipe, which
#: trained on those frames; L→T→LT's localizer needed 1.35). Refit after retraining the
#: localizer (tests/test_fusion_ground.py checks it).
NET_B_SCALE = 1.15
#: Whether the network's position is fused with the feet's under an estimated camera (one with a
#: spread: the self-calibration, or a file `mtvideo calibrate` wrote). Off: the feet place
#: everyone whose feet are seen, the network the rest. Decided on the simulator (108
#: self-calibrated cameras of real ETH/UCY walkers, ``benchmarks/feet_first.py --cameras 130
#: --seed 1``): BEV error per camera median / p90 1.32 / 5.24 m feet first against 1.94 / 7.65 m
#: with the network fused, lower on 87 of the 108 cameras (docs/provenance.md).
NET_WITH_ESTIMATED_CAMERA = False
#: Where the feet are not seen, the network's distance is blended with a one-factor height prior
#: (:func:`mtvideo.pipeline.localize.height_prior_distance`): the network's weight, the prior's
#: factor and the blend's Laplace b per metre of distance (its mean relative |error|), fitted on
#: KITTI train.json's real OpenPifpaf people with the ankles, or the knees and ankles, cut off
#: (``benchmarks/ground.py --feetless``: the same in every fold; out of fold mean |Δr| 1.48 /
#: 1.44 m against the network's 3.04 / 4.51 m; docs/provenance.md). 1.0: the network alone.
FEETLESS_NET_WEIGHT = 0.15
PRIOR_FACTOR = 1.03
FEETLESS_B_REL = 0.087
#: Under an estimated camera, the share of a person's reported b that the camera's spread adds
#: (tilt, height and focal standard deviations, each taken in quadrature as if independent) is
#: multiplied by this. The self-calibration fits the tilt and the height to the same feet and
#: heads, so their errors come together (a steeper tilt with a higher camera) and their effects
#: on a ground position partly cancel: summed as independent they overstate its error. Fitted on
#: the simulator, seed 1 (108 self-calibrated cameras, feet first), so that half of the BEV
#: errors lie within b ln 2 (``benchmarks/feet_first.py --cameras 130 --seed 1
#: --fit-camera-share``; docs/provenance.md). 1.0: the quadrature sum as it was.
CAMERA_SHARE_SCALE = 0.73


@dataclass(frozen=True)
class FeetModel:
    """How the feet place a person on the ground, and how much that is trusted against the
    network: the constants above, as one settings group (``ModelSettings.feet``)."""

    ankle_height_m: float = ANKLE_HEIGHT_M
    box_weight: float = BOX_WEIGHT
    feet_err_frac: float = FEET_ERR_FRAC
    contact_std_m: float = CONTACT_STD_M
    box_edge_margin_px: float = BOX_EDGE_MARGIN_PX
    net_b_scale: float = NET_B_SCALE
    net_with_estimated_camera: bool = NET_WITH_ESTIMATED_CAMERA
    feetless_net_weight: float = FEETLESS_NET_WEIGHT
    prior_factor: float = PRIOR_FACTOR
    feetless_b_rel: float = FEETLESS_B_REL
    camera_share_scale: float = CAMERA_SHARE_SCALE


#: the constants as fitted, the default of every caller
DEFAULT_FEET = FeetModel()


def ground_position(
    camera: Camera,
    keypoints_px_undistorted: np.ndarray,
    boxes_px: np.ndarray,
    pose_std_deg: float = 0.0,
    feet: FeetModel = DEFAULT_FEET,
    height_rel_std: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each person's ground position from where the feet are seen, its uncertainty, usability.

    Two views of the feet, averaged (``BOX_WEIGHT``): the ankles' (confidence-weighted) midpoint
    intersected with the plane Z = ``ANKLE_HEIGHT_M``, and the bottom centre of the box
    intersected with Z = 0.

    Args:
        camera: a camera with a known pose (world frame Z up, ground Z = 0).
        keypoints_px_undistorted: (N, 17, 3) undistorted pixels + confidence.
        boxes_px: (N, 4) x1, y1, x2, y2 in the image's own (distorted) pixels, as the tracker
            gives them; the bottom centre is undistorted here.
        pose_std_deg: the uncertainty of the camera's tilt (degrees, one standard deviation),
            e.g. of a self-calibration or an assumed level camera; 0 for a measured calibration.
            A ray's elevation error moves the ground point along the ray like a pixel error.
        height_rel_std: the relative uncertainty of the camera's height (a self-calibration's):
            every ground point's distance from the camera's foot point scales with the height.

    Returns:
        xy_world (N, 2), sigma_m (N,) the Laplace scale b of the position's error (its error
        distance has median b ln 2; see docs/evaluation.md), and usable (N,) False where the feet
        are not seen (both ankles under ``MIN_ANKLE_CONF``, or the box cut by the lower image
        edge); xy and sigma are NaN there.
    """
    kps = np.asarray(keypoints_px_undistorted, dtype=np.float64).reshape(-1, 17, 3)
    boxes = np.asarray(boxes_px, dtype=np.float64).reshape(-1, 4)
    n = len(kps)
    xy = np.full((n, 2), np.nan)
    sigma = np.full(n, np.nan)
    if n == 0:
        return xy, sigma, np.zeros(0, bool)
    ankle_uv, ankle_seen = ankle_midpoint(kps)
    ankle_xy, ankle_hit = camera.meet_plane(camera.rays_world(ankle_uv), feet.ankle_height_m)
    bottom = np.c_[0.5 * (boxes[:, 0] + boxes[:, 2]), boxes[:, 3]]
    box_xy, box_hit = camera.ground_point(bottom)
    not_cut = np.isfinite(boxes).all(axis=1)
    if camera.image_size is not None:
        not_cut &= boxes[:, 3] < camera.image_size[1] - feet.box_edge_margin_px
    usable = ankle_seen & ankle_hit & box_hit & not_cut
    if not usable.any():
        return xy, sigma, usable
    w = feet.box_weight
    xy[usable] = (1.0 - w) * ankle_xy[usable] + w * box_xy[usable]
    # along-ray error per pixel of vertical error: (d² + H²) / (f H) at ground distance d
    height_px = np.maximum(boxes[usable, 3] - boxes[usable, 1], 1.0)
    err_px = np.maximum(feet.feet_err_frac * height_px, ANKLE_ERR_MIN_PX)
    H = camera.center_world[2]
    d = np.linalg.norm(xy[usable] - camera.center_world[:2], axis=1)
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    # elevation error of the ray (rad): the two cues' pixel errors taken as independent, so
    # their weighted mean has sqrt(w_a² + w_b²) of one cue's; a tilt error moves both alike
    mix = np.hypot(1.0 - w, w)
    angle = np.hypot(mix * err_px / f, np.radians(pose_std_deg))
    std = np.sqrt(
        np.square(angle * (d**2 + H**2) / H) + feet.contact_std_m**2 + np.square(height_rel_std * d)
    )
    sigma[usable] = LAPLACE_B_PER_STD * std
    return xy, sigma, usable


def scale_camera_share(b: np.ndarray, b_noise: np.ndarray, scale: float) -> np.ndarray:
    """The Laplace scale b (N,) with the camera's share rescaled: ``b_noise`` is the same
    position's b without the camera's spread, and the rest of ``b²`` is that share, multiplied
    by ``scale²``. The position is not touched; a camera without spread (``b == b_noise``)
    keeps its b, and so does a b that is not finite (NaN where nobody is placed)."""
    b = np.asarray(b, dtype=np.float64)
    b_noise = np.asarray(b_noise, dtype=np.float64)
    finite = np.isfinite(b) & np.isfinite(b_noise)
    with np.errstate(invalid="ignore"):
        share = np.maximum(np.square(b) - np.square(b_noise), 0.0)
        return np.where(finite, np.sqrt(np.square(b_noise) + scale**2 * share), b)


def fuse_ground(
    xy_geo: np.ndarray,
    sigma_geo: np.ndarray,
    usable: np.ndarray,
    xy_net: np.ndarray,
    b_net: np.ndarray,
    b_net_scale: float = NET_B_SCALE,
    net_rel_std: float = 0.0,
    origin_xy: np.ndarray | None = None,
    feet_first: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """One ground position (N, 2) and Laplace scale b (N,) from the feet and the network.

    With ``feet_first`` the feet's position and b are kept wherever they are usable, and the
    network's only where they are not (an estimated camera, ``NET_WITH_ESTIMATED_CAMERA``).

    ``b_net`` (the localizer's ``sigma_m``) is first multiplied by ``b_net_scale``; with
    ``net_rel_std`` (the relative uncertainty of an estimated focal length, to which the
    network's distances are proportional) the network's position also gets that share of its
    ground distance from ``origin_xy`` (the camera's foot point) in quadrature. Then
    inverse-variance weighting of the two positions (a Laplace of scale b has variance 2b²);
    where the feet are not usable, or either input is not finite, the usable one is kept as is.
    """
    xy_net = np.asarray(xy_net, dtype=np.float64)
    b_net = b_net_scale * np.asarray(b_net, dtype=np.float64)
    if net_rel_std > 0 and origin_xy is not None:
        d_net = np.linalg.norm(xy_net - np.asarray(origin_xy, dtype=np.float64), axis=-1)
        # the same Gaussian-to-Laplace conversion as the feet's (LAPLACE_B_PER_STD)
        b_net = np.hypot(b_net, LAPLACE_B_PER_STD * net_rel_std * d_net)
    xy = xy_net.copy()
    b = b_net.copy()
    geo_ok = (
        np.asarray(usable, bool)
        & np.isfinite(xy_geo).all(axis=-1)
        & np.isfinite(sigma_geo)
        & (np.asarray(sigma_geo) > 0)
    )
    net_ok = np.isfinite(xy_net).all(axis=-1) & np.isfinite(b_net) & (b_net > 0)
    only_geo = geo_ok & ~net_ok
    xy[only_geo] = np.asarray(xy_geo)[only_geo]
    b[only_geo] = np.asarray(sigma_geo)[only_geo]
    both = geo_ok & net_ok
    if feet_first:
        xy[both] = np.asarray(xy_geo)[both]
        b[both] = np.asarray(sigma_geo)[both]
        return xy, b
    if both.any():
        wg = 1.0 / (2.0 * np.square(np.asarray(sigma_geo)[both]))
        wn = 1.0 / (2.0 * np.square(b_net[both]))
        xy[both] = (wg[:, None] * np.asarray(xy_geo)[both] + wn[:, None] * xy_net[both]) / (
            wg + wn
        )[:, None]
        b[both] = np.sqrt(1.0 / (wg + wn) / 2.0)
    return xy, b
