"""``self_calibrate``: a camera from the people of a video's frames, with a bootstrap.

The uncertainty is a bootstrap over people: tracks
(:class:`mtvideo.calibration.observation_stream.ObservationStream`) are drawn with replacement,
and each replicate's camera is the fit's linearised response to those weights
(:mod:`mtvideo.calibration.linearized`), not a refit, so it costs nothing per replicate. A
camera is reported only when enough people were seen and the focal length is determined;
otherwise ``ok`` is False with a one-line reason (the caller falls back to its default camera).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable

import numpy as np

# the Student t quantile of scipy.stats' t.ppf, without importing scipy.stats (0.7-1 s at start)
from scipy.special import stdtrit

from mtvideo.calibration import people, plumb_lines
from mtvideo.calibration.ground_distance import GroundDistance, anchor
from mtvideo.calibration.linearized import replicates
from mtvideo.calibration.observation_stream import ObservationStream, stream_of
from mtvideo.calibration.observations import Observations, collapse_static, thin
from mtvideo.calibration.people import Fit, fit_people
from mtvideo.calibration.plumb_lines import straight_cue
from mtvideo.calibration.result import (
    QUANTITIES,
    STATURE_MEAN_M,
    STATURE_MEAN_SD_M,
    STATURE_SD_M,
    SelfCalibration,
    quantities,
)
from mtvideo.calibration.scene_lines import vertical_cue, vertical_edges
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
#: Most observations the fit uses (a long clip is thinned evenly, every person kept): the cost
#: of the fit is bounded, whatever the clip's length.
MAX_FIT_OBSERVATIONS = 500
#: Widening of each quantity's linearised spread so that its 68 % interval holds the truth 68 %
#: of the time on the simulator: the bootstrap sees the people's scatter, not the errors they
#: all share (lean, gait, lens, the body model). FOV (and focal), height and pitch: fitted on
#: 100 cameras of ``benchmarks/calibration.py --sim 100 --level 0 --seed 1`` (85 calibrated),
#: the 68th percentile of |error| / spread (``--fit-intervals``); seed 0 is the check. The roll's
#: is older (24 cameras of the synthetic-walk table, seed 0) and was not refitted.
INTERVAL_WIDENING = {
    "hfov_deg": 1.28,
    "focal_px": 1.28,
    "height_m": 1.05,
    "pitch_deg": 1.14,
    "roll_deg": 1.75,
}
#: The error the model leaves even on the largest crowds, as (absolute, relative) standard
#: deviations: about the median errors of the 40-person crowds of the same simulator run. Five
#: people can agree by chance, and their spread alone then claims a tenth of a degree.
MODEL_ERROR_FLOOR = {
    "hfov_deg": (0.0, 0.015),
    "focal_px": (0.0, 0.015),
    "height_m": (0.0, 0.02),
    "pitch_deg": (0.4, 0.0),
    "roll_deg": (0.3, 0.0),
}
#: Seconds (``T0``) in the widening ``sqrt(1 + (T0 / T)²)`` of every spread, where ``T`` is
#: how long the people who move are seen (the median of their tracks' spans, :func:`track_seconds`):
#: the linearised bootstrap over people sees their scatter, not what short tracks leave
#: undetermined for all of them, and on 12-frame clips at 7 fps (1.6 s) its pitch intervals held
#: the truth 58 % of the time. Fitted on seed 1 of ``benchmarks/calibration.py --sim`` with
#: 12- and 30-frame clips at 7 fps and the default 40 frames at 2 fps (``--fit-intervals``,
#: docs/calibration.md step 6); seed 0 is the check. It widens 7.5 s tracks (the default
#: test's) by 0.6 % and a 1.6 s clip's spreads by 14 %.
SHORT_TRACK_S = 0.85
#: Fields of view (degrees) outside which the estimate is taken as unknown (search edges).
HFOV_LIMITS = (12.0, 140.0)


def self_calibrate(
    frames: Iterable[tuple[float, list[Person]]] | ObservationStream,
    image_size: tuple[int, int],
    stature_m: float = STATURE_MEAN_M,
    fps: float | None = None,
    *,
    stature_sd_m: float = STATURE_SD_M,
    bootstrap: int = 400,
    seed: int = 0,
    min_people: int = MIN_PEOPLE,
    ground_distance: GroundDistance | None = None,
    lines: np.ndarray | None = None,
) -> SelfCalibration:
    """Estimate focal length, height, pitch and roll from upright people.

    Args:
        frames: ``(time_s, people)`` of each analysed frame, or an :class:`ObservationStream`
            that was fed them (the pipeline's: every analysed frame, in bounded memory).
        image_size: ``(width, height)`` of the frames.
        stature_m: mean stature of the people (the prior; ``stature_sd_m`` its per-person spread).
        fps: unused by the fit (times come with the frames); accepted for the pipeline's call.
        bootstrap: replicates of the linearised bootstrap over people (0: no uncertainty).
        seed: random seed of the bootstrap (the fit is deterministic: same input, same result).
        min_people: fewest distinct people to accept.
        ground_distance: two ground points and their distance: the scale of the camera
            instead of the stature prior (:mod:`mtvideo.calibration.ground_distance`).
        lines: straight segments (M, 4) of the scene (``u1, v1, u2, v2``); its vertical edges
            join the people as evidence (:mod:`mtvideo.calibration.scene_lines`).
    """
    del fps  # the frames carry their times
    width = int(image_size[0])
    size = (int(image_size[0]), int(image_size[1]))
    if not isinstance(frames, ObservationStream):
        frames = stream_of(frames)
    base = {
        "image_size": size,
        "stature_m": stature_m,
        "stature_sd_m": stature_sd_m,
        "n_frames": frames.n_frames,
    }
    obs, n_static = collapse_static(frames.observations())
    obs = thin(obs, MAX_FIT_OBSERVATIONS)
    if obs.n_tracks < min_people or len(obs) < MIN_OBSERVATIONS:
        reason = (
            f"too few usable people: {obs.n_tracks} people in {len(obs)} upright "
            f"observations (need {min_people} people and {MIN_OBSERVATIONS} observations)"
        )
        return _too_few(reason, obs, n_static, base)
    rng = np.random.default_rng(seed)
    segments = np.zeros((0, 4)) if lines is None else np.asarray(lines, np.float64).reshape(-1, 4)
    fit, used, motion = fit_people(obs, size, stature_m, stature_sd_m, rng, _cues(segments, size))
    if fit is None or motion is None or used.n_tracks < min_people:
        reason = (
            f"too few usable people: {used.n_tracks} people stand on the ground in front "
            f"of the camera (need {min_people})"
        )
        return _too_few(reason, used, n_static, base)
    est = quantities(fit.focal_px, fit.height_m, fit.pitch_rad, fit.roll_rad, width, fit.k1)
    reps = _replicates(fit, width, bootstrap, rng)
    sys_h = est["height_m"] * STATURE_MEAN_SD_M / stature_m
    seen_s = track_seconds(used)
    spread, interval = _summaries(est, reps, used.n_tracks, sys_h, seen_s)
    extra = {"fit": fit, "solver_steps": list(fit.solver_steps), "solver_converged": fit.converged,
             "track_seconds": seen_s, **_verticals(fit, segments, size)}  # fmt: skip
    if ground_distance is not None and _unknown_focal(est, spread) is None:
        # the scale from the ground, not from the statures
        est, reps, info = anchor(est, reps, size, ground_distance)
        spread, interval = _summaries(est, reps, used.n_tracks, 0.0, seen_s)
        extra.update(info)
    common = {**base, "spread": spread, "interval": interval, "n_people": used.n_tracks,
              "n_observations": len(used), "n_static": n_static, "rms_px": fit.rms_px,
              "inlier_fraction": float(fit.inlier.mean()), "bootstrap": len(reps),
              "extra": extra}  # fmt: skip
    return _verdict(est, spread, fit, used, min_people, common)


def _cues(segments: np.ndarray, size: tuple[int, int]) -> list:
    """The fit's cues beyond the people's points: the defaults, and the scene's edges."""
    cues = list(people.default_cues())
    if len(segments):
        cues.append(vertical_cue(segments))
        if plumb_lines.USE_STRAIGHT:
            cues.append(straight_cue(segments, size))
    return cues


def _verticals(fit: Fit, segments: np.ndarray, size: tuple[int, int]) -> dict:
    """The description's entries for the segments that are vertical under the fitted camera
    (:func:`mtvideo.calibration.scene_lines.vertical_edges`); none without segments."""
    if not len(segments):
        return {}
    chosen = vertical_edges(segments, size, fit.focal_px, fit.pitch_rad, fit.roll_rad, fit.k1)
    return {
        "vertical_segments": chosen,
        "scene_lines": {"segments": len(segments), "vertical": len(chosen)},
    }


def _verdict(
    est: dict, spread: dict, fit: Fit, used: Observations, min_people: int, common: dict
) -> SelfCalibration:
    """The result: the camera, or why the people do not determine it."""
    inliers = common["inlier_fraction"]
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


def _replicates(fit: Fit, width: int, n: int, rng: np.random.Generator) -> list[dict]:
    """The quantities of ``n`` linearised bootstrap replicates over the people (see
    :mod:`mtvideo.calibration.linearized`): cheap, so their number does not cost time."""
    if fit.influence is None or n <= 0:
        return []
    base = np.array([math.log(fit.focal_px), fit.pitch_rad, fit.roll_rad, math.log(fit.height_m)])
    shifts = replicates(fit.influence, n, rng)
    k1 = np.minimum(fit.k1 + shifts[:, 4], people.K1_MAX)
    return [
        quantities(math.exp(g[0]), math.exp(g[3]), g[1], g[2], width, float(k))
        for g, k in zip(base + shifts[:, :4], k1, strict=True)
    ]


def track_seconds(obs: Observations) -> float | None:
    """How long the people who move are seen: the median over the tracks of more than one
    observation of their first-to-last span (seconds); None when nobody moves (the standers
    are one observation each, :func:`~mtvideo.calibration.observations.collapse_static`)."""
    spans = []
    for t in range(obs.n_tracks):
        times = obs.time_s[obs.track == t]
        if len(times) > 1:
            spans.append(float(times.max() - times.min()))
    return float(np.median(spans)) if spans else None


def short_track_widening(seconds: float | None) -> float:
    """The factor :data:`SHORT_TRACK_S` puts on every spread for tracks seen ``seconds``."""
    if seconds is None:
        return 1.0
    return math.sqrt(1.0 + (SHORT_TRACK_S / max(seconds, 1e-3)) ** 2)


def _summaries(
    est: dict, reps: list[dict], n_people: int, height_sys_m: float, seen_s: float | None
) -> tuple[dict, dict]:
    """Standard deviations and 68 % intervals (``est`` ± one of them): the replicates' spread,
    for the height with the crowd's systematic stature error (``height_sys_m``) added, and the
    model's floor (:data:`MODEL_ERROR_FLOOR`), widened
    for few people (Student's t with ``n_people - 1`` degrees of freedom, and the cluster
    correction ``n/(n-1)``), for short tracks (``seen_s``, :data:`SHORT_TRACK_S`) and by
    :data:`INTERVAL_WIDENING` for what the linearised bootstrap does not see."""
    spread: dict[str, float | None] = {}
    interval: dict[str, list[float] | None] = {}
    n = max(n_people, 2)
    few = float(stdtrit(n - 1, 0.84)) * math.sqrt(n / (n - 1)) * short_track_widening(seen_s)
    for k in QUANTITIES:
        if len(reps) < 5:
            spread[k], interval[k] = None, None
            continue
        sd = float(np.std([r[k] for r in reps], ddof=1))
        if k == "height_m":
            sd = math.hypot(sd, height_sys_m)
        floor_abs, floor_rel = MODEL_ERROR_FLOOR.get(k, (0.0, 0.0))
        sd = math.hypot(sd, floor_abs, floor_rel * abs(est[k]))
        sd *= few * INTERVAL_WIDENING.get(k, 1.0)
        spread[k] = sd
        interval[k] = [round(est[k] - sd, 4), round(est[k] + sd, 4)]
    return spread, interval
