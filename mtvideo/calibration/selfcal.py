"""``self_calibrate``: a camera from the people of a sample of frames, with a bootstrap.

The uncertainty is a bootstrap over people: tracks (see
:func:`mtvideo.calibration.observations.link_tracks`) are drawn with replacement and the
refinement is rerun from the full fit. A camera is reported only when enough people were seen and
the focal length is determined; otherwise ``ok`` is False with a one-line reason (the caller falls
back to its default camera).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable

import numpy as np

from mtvideo.calibration import people
from mtvideo.calibration.observations import Observations, collapse_static, extract
from mtvideo.calibration.people import Fit, fit_people, refine, rescale_to_prior
from mtvideo.calibration.result import (
    QUANTITIES,
    STATURE_MEAN_M,
    STATURE_MEAN_SD_M,
    STATURE_SD_M,
    SelfCalibration,
    quantities,
)
from mtvideo.pose.types import Person

log = logging.getLogger(__name__)

#: Fewest distinct people (tracks; a person who never moves counts once) to calibrate from.
MIN_PEOPLE = 5
#: Fewest usable observations (person × frame).
MIN_OBSERVATIONS = 30
#: Largest bootstrap relative spread of the focal length for it to count as known.
MAX_FOCAL_REL_STD = 0.30
#: Fewest agreeing observations, as a share of the usable ones.
MIN_INLIER_FRACTION = 0.5
#: Least convergence of vertical lines (degrees between the image centre's vertical and the one at
#: the left or right edge) for the focal length to count as observable: below it the camera is
#: nearly level and the vertical vanishing point too far away.
MIN_CONVERGENCE_DEG = 3.0
#: Fields of view (degrees) outside which the estimate is taken as unknown (search edges).
HFOV_LIMITS = (12.0, 140.0)


def self_calibrate(
    frames: Iterable[tuple[float, list[Person]]],
    image_size: tuple[int, int],
    stature_m: float = STATURE_MEAN_M,
    fps: float | None = None,
    *,
    stature_sd_m: float = STATURE_SD_M,
    bootstrap: int = 20,
    seed: int = 0,
    min_people: int = MIN_PEOPLE,
) -> SelfCalibration:
    """Estimate focal length, height, pitch and roll from upright people.

    Args:
        frames: ``(time_s, people)`` of each analysed frame (any sample of the video's frames).
        image_size: ``(width, height)`` of the frames.
        stature_m: mean stature of the people (the prior; ``stature_sd_m`` its per-person spread).
        fps: unused by the fit (times come with the frames); accepted for the pipeline's call.
        bootstrap: replicates of the bootstrap over people (0: no uncertainty).
        seed: random seed of RANSAC and the bootstrap (same input, same result).
        min_people: fewest distinct people to accept.
    """
    del fps  # the frames carry their times
    width = int(image_size[0])
    size = (int(image_size[0]), int(image_size[1]))
    frames = list(frames)
    base = {
        "image_size": size,
        "stature_m": stature_m,
        "stature_sd_m": stature_sd_m,
        "n_frames": len(frames),
    }
    obs, n_static = collapse_static(extract(frames))
    if obs.n_tracks < min_people or len(obs) < MIN_OBSERVATIONS:
        reason = (
            f"too few usable people: {obs.n_tracks} people in {len(obs)} upright "
            f"observations (need {min_people} people and {MIN_OBSERVATIONS} observations)"
        )
        return _too_few(reason, obs, n_static, base)
    rng = np.random.default_rng(seed)
    fit, used, motion = fit_people(obs, size, stature_m, stature_sd_m, rng)
    if fit is None or motion is None or used.n_tracks < min_people:
        reason = (
            f"too few usable people: {used.n_tracks} people stand on the ground in front "
            f"of the camera (need {min_people})"
        )
        return _too_few(reason, used, n_static, base)
    est = quantities(fit.focal_px, fit.height_m, fit.pitch_rad, fit.roll_rad, width, fit.k1)
    reps = [
        quantities(r.focal_px, r.height_m, r.pitch_rad, r.roll_rad, width, r.k1)
        for r in _bootstrap(used, size, fit, motion, stature_m, stature_sd_m, bootstrap, rng)
    ]
    spread, interval = _summaries(est, reps)
    # the crowd's mean stature is uncertain too: a systematic share of the height
    if spread["height_m"] is not None:
        sys_h = est["height_m"] * STATURE_MEAN_SD_M / stature_m
        spread["height_m"] = math.hypot(spread["height_m"], sys_h)
    inliers = float(fit.inlier.mean())
    common = {
        **base,
        "spread": spread,
        "interval": interval,
        "n_people": used.n_tracks,
        "n_observations": len(used),
        "n_static": n_static,
        "rms_px": fit.rms_px,
        "inlier_fraction": inliers,
        "bootstrap": len(reps),
        "extra": {"fit": fit},
    }
    reason = _unknown_focal(est, spread)
    if reason is not None:
        est_partial = {**est, "focal_px": None, "hfov_deg": None}
        return SelfCalibration(ok=False, reason=reason, estimate=est_partial, **common)
    if used.n_tracks < min_people:
        reason = f"too few usable people: {used.n_tracks} (need {min_people})"
        return SelfCalibration(ok=False, reason=reason, estimate=est, **common)
    if inliers < MIN_INLIER_FRACTION:
        reason = (
            f"the people do not agree on one camera ({100 * inliers:.0f} % of the "
            "observations fit): moving camera, or few upright walkers"
        )
        return SelfCalibration(ok=False, reason=reason, estimate=est, **common)
    note = f"{used.n_tracks} people, {len(used)} observations, RMS {fit.rms_px:.1f} px"
    return SelfCalibration(ok=True, reason=note, estimate=est, **common)


def _unknown_focal(est: dict, spread: dict) -> str | None:
    """Why the focal length counts as unknown, or None."""
    hfov = est["hfov_deg"]
    rel = spread.get("focal_px")
    tilt = math.tan(math.radians(abs(est["pitch_deg"])))
    converge = math.degrees(math.atan(math.tan(math.radians(hfov / 2)) * tilt))
    level = converge < MIN_CONVERGENCE_DEG
    why = "camera nearly level (vertical lines nearly parallel)" if level else "weak perspective"
    if level:
        return (
            f"focal length not observable: {why}: pitch {est['pitch_deg']:.1f}°, verticals "
            f"converge by {converge:.1f}° across the image (need {MIN_CONVERGENCE_DEG:g}°)"
        )
    if not HFOV_LIMITS[0] < hfov < HFOV_LIMITS[1]:
        return f"focal length not observable: {why}; estimate at the search limit ({hfov:.0f}°)"
    if rel is not None and rel / est["focal_px"] > MAX_FOCAL_REL_STD:
        return (
            f"focal length not observable: {why}; bootstrap spread "
            f"±{100 * rel / est['focal_px']:.0f} % (limit {100 * MAX_FOCAL_REL_STD:.0f} %)"
        )
    return None


def _too_few(reason: str, obs: Observations, n_static: int, base: dict) -> SelfCalibration:
    """The fallback result when the people do not allow an estimate."""
    return SelfCalibration(
        ok=False,
        reason=reason,
        n_people=obs.n_tracks,
        n_observations=len(obs),
        n_static=n_static,
        **base,
    )


def _bootstrap(
    obs: Observations,
    size: tuple[int, int],
    fit: Fit,
    motion: tuple[np.ndarray, np.ndarray],
    stature_m: float,
    stature_sd_m: float,
    n: int,
    rng: np.random.Generator,
) -> list[Fit]:
    """Refits on people drawn with replacement, each started from the full fit."""
    members = [np.flatnonzero(obs.track == t) for t in range(obs.n_tracks)]
    out = []
    if obs.n_tracks == 0:  # nobody left to resample: no spread
        return out
    for _ in range(n):
        pick = rng.integers(0, obs.n_tracks, obs.n_tracks)
        idx = np.concatenate([members[t] for t in pick])
        track = np.concatenate([np.full(len(members[t]), k) for k, t in enumerate(pick)])
        sample = Observations(
            uv=obs.uv[idx],
            sigma=obs.sigma[idx],
            ratio=obs.ratio[idx],
            mask=obs.mask[idx],
            frame=obs.frame[idx],
            time_s=obs.time_s[idx],
            track=track,
            size_px=obs.size_px[idx],
        )
        g = fit.x0[:4]
        x0 = np.concatenate([g, fit.ground[idx, 0], fit.ground[idx, 1], np.log(fit.stature[pick])])
        sub_motion = (motion[0][idx], motion[1][idx])
        rep = refine(
            sample,
            size,
            x0,
            stature_m,
            stature_sd_m,
            sub_motion,
            max_nfev=60,
            facing=people.USE_FACING,
            k1=fit.k1,
        )
        out.append(rescale_to_prior(rep, stature_m, stature_sd_m))
    return out


def _summaries(est: dict, reps: list[dict]) -> tuple[dict, dict]:
    spread: dict[str, float | None] = {}
    interval: dict[str, list[float] | None] = {}
    for k in QUANTITIES:
        if len(reps) < 5:
            spread[k], interval[k] = None, None
            continue
        vals = np.array([r[k] for r in reps])
        spread[k] = float(np.std(vals, ddof=1))
        lo, hi = np.percentile(vals, [16, 84])
        interval[k] = [round(float(lo), 4), round(float(hi), 4)]
    return spread, interval
