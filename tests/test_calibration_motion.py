"""The steady-walking cue of the self-calibration (:mod:`mtvideo.calibration.motion`): its
triplets, its derivatives, and that steady walkers pin down the camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mtvideo.calibration import motion
from mtvideo.calibration.observation_stream import extract
from mtvideo.calibration.observations import Observations
from mtvideo.calibration.people import _Problem
from mtvideo.synth.simulated_crowd import simulated_crowd


def _observations(track: list[int], time_s: list[float]) -> Observations:
    """Observations of the given tracks and times (the parts are not used here)."""
    n = len(track)
    return Observations(
        uv=np.zeros((n, 4, 2)),
        sigma=np.ones((n, 4)),
        ratio=np.zeros((n, 4)),
        mask=np.ones((n, 4), bool),
        frame=np.arange(n),
        time_s=np.asarray(time_s, float),
        track=np.asarray(track, np.int64),
        size_px=np.full(n, 100.0),
    )


def test_triplets_follow_each_track_in_time_and_skip_gaps():
    # track 0 out of order with a 2 s gap; track 1 interleaved; track 2 too short
    obs = _observations(
        [0, 1, 0, 1, 0, 1, 0, 0, 2, 2], [1.0, 0.0, 0.5, 0.5, 0.0, 1.0, 3.0, 3.5, 0.0, 0.5]
    )
    got = {tuple(int(i) for i in row) for row in motion.triplets(obs)}
    # track 0 in time order is 4 (0.0), 2 (0.5), 0 (1.0), 6 (3.0), 7 (3.5): only the first
    # three are within 1 s of each other; track 1 is 1 (0.0), 3 (0.5), 5 (1.0)
    assert got == {(4, 2, 0), (1, 3, 5)}


@pytest.fixture(scope="module")
def crowd():
    return simulated_crowd(np.random.default_rng(3), 8.0, 20.0, 2.0, 60.0, n_people=12)


@pytest.mark.parametrize("form", ["speed", "accel"])
def test_jacobian_matches_finite_differences(crowd, form):
    obs = extract(crowd.frames)
    prob = _Problem(obs, crowd.image_size, 1.7, 0.09, lens=True)
    block = motion.SteadyWalking(prob, form)
    assert len(block.idx) > 50
    rng = np.random.default_rng(0)
    x = np.r_[math.log(900.0), 0.3, 0.0, math.log(8.0), rng.normal(0.0, 5.0, 2 * prob.n),
              np.zeros(prob.t), prob.x_extra()]  # fmt: skip
    jac = block.jacobian(prob, x).toarray()
    assert jac.shape == (len(block.residuals(prob, x)), len(x))
    assert len(block.clusters(prob, prob.t)) == len(jac)
    eps = 1e-6
    # the ground points of a spread sample of triplets (and the camera's columns: no effect)
    some = block.idx[:: max(1, len(block.idx) // 12)].ravel()
    for j in np.unique(np.r_[0:4, 4 + some, 4 + prob.n + some]):
        d = np.zeros(len(x))
        d[j] = eps
        num = (block.residuals(prob, x + d) - block.residuals(prob, x - d)) / (2 * eps)
        np.testing.assert_allclose(jac[:, j], num, atol=1e-5 * max(1.0, np.abs(num).max()))


def _walker_cost(focal_scale: float, pitch_deg: float, form: str) -> float:
    """The cue's squared residuals of straight walkers at 1.3 m/s crossing a camera's view
    diagonally, their feet seen by the true camera (6 m high, pitched 20°, f = 1000 px) and put
    back on the ground by another one (``focal_scale`` × f, pitched ``pitch_deg``)."""
    true_pitch, f, h = math.radians(20.0), 1000.0, 6.0
    t = np.arange(16) * 0.5
    tracks, times, ground = [], [], []
    for k, (x0, y0, heading) in enumerate([(-6.0, 8.0, 0.6), (5.0, 25.0, 2.4), (0.0, 30.0, -1.6)]):
        p = np.c_[x0 + 1.3 * t * math.cos(heading), y0 + 1.3 * t * math.sin(heading)]
        # the self frame looks along +Y: camera coordinates (x right, y down, z forward)
        cy, sy = math.cos(true_pitch), math.sin(true_pitch)
        zc = p[:, 1] * cy + h * sy
        yc = -p[:, 1] * sy + h * cy
        u, v = f * p[:, 0] / zc, f * yc / zc
        fw, pw = f * focal_scale, math.radians(pitch_deg)
        cw, sw = math.cos(pw), math.sin(pw)
        # the ray (u/fw, v/fw, 1) rotated to the world meets the ground
        down = (v / fw) * cw + sw
        depth = h / down
        ground.append(np.c_[depth * u / fw, depth * (cw - (v / fw) * sw)])
        tracks += [k] * len(t)
        times += list(t)
    obs = _observations(tracks, times)
    g = np.concatenate(ground)
    prob = _Problem(obs, (1280, 720), 1.7, 0.09, lens=False)
    x = np.r_[0.0, 0.0, 0.0, 0.0, g[:, 0], g[:, 1], np.zeros(prob.t), prob.x_extra()]
    return float(np.sum(motion.SteadyWalking(prob, form).residuals(prob, x) ** 2))


@pytest.mark.parametrize("form", ["speed", "accel"])
def test_steady_walkers_cost_more_under_a_wrong_camera(form):
    assert _walker_cost(1.0, 20.0, form) < 1e-12  # the right camera keeps them steady
    # each way of each error: a small one costs, a larger one costs more
    for small, large in (((0.9, 20.0), (0.8, 20.0)), ((1.12, 20.0), (1.25, 20.0)),
                         ((1.0, 17.0), (1.0, 14.0)), ((1.0, 23.0), (1.0, 26.0))):  # fmt: skip
        c_small, c_large = _walker_cost(*small, form), _walker_cost(*large, form)
        assert 0.2 < c_small < c_large, (small, c_small, large, c_large)


def test_the_benchmark_flags_reach_a_worker_process(monkeypatch):
    """``--no-motion`` / ``--motion-form`` travel to the ``--sim`` workers as settings."""
    import importlib.util
    from pathlib import Path

    from mtvideo.calibration import people

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "calibration.py"
    spec = importlib.util.spec_from_file_location("calibration_benchmark", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    monkeypatch.setattr(people, "USE_MOTION", people.USE_MOTION)
    monkeypatch.setattr(motion, "FORM", motion.FORM)
    parsed = {"no_facing": False, "no_lens": False, "k1_prior_sd": None, "lens_bic": False,
              "face_sd": None, "k1_max": None, "stature_prior": None}  # fmt: skip
    args = type("Args", (), {**parsed, "no_motion": False, "motion_form": "accel"})()
    settings = bench.fit_settings(args)
    bench.apply_settings(settings)
    assert people.USE_MOTION is True and motion.FORM == "accel"
    assert [c.__name__ for c in people.default_cues()] == ["steady_walking"]
    args.no_motion = True
    bench.apply_settings(bench.fit_settings(args))
    assert people.USE_MOTION is False and people.default_cues() == ()
    # --stature-prior too (the statures' prior rows, calibration/stature_prior.py)
    from mtvideo.calibration import stature_prior

    monkeypatch.setattr(stature_prior, "FORM", stature_prior.FORM)
    args.stature_prior = "gauss"
    bench.apply_settings(bench.fit_settings(args))
    assert stature_prior.FORM == "gauss"
