"""What keeps the self-calibration's cost bounded: the analytic Jacobian of the refinement, the
thinning of a long clip's observations and the linearised bootstrap (simulated crowds)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative

from mtvideo.calibration import people, self_calibrate, stature_prior
from mtvideo.calibration.observation_stream import extract
from mtvideo.calibration.observations import collapse_static, thin
from mtvideo.calibration.people_jacobian import jacobian
from mtvideo.calibration.selfcal import MAX_FIT_OBSERVATIONS
from mtvideo.synth.simulated_crowd import simulated_crowd


def _crowd_observations(n_people: int, frames: int, seed: int = 1):
    crowd = simulated_crowd(
        np.random.default_rng(seed), 7.0, 16.5, 3.0, 36.0, n_people=n_people, frames=frames
    )
    obs, _ = collapse_static(extract(crowd.frames))
    return crowd, obs


@pytest.mark.parametrize("form", ["mixture", "gauss"])
def test_analytic_jacobian_matches_finite_differences(monkeypatch, form):
    """Exact at statures far from the prior too (children, tall adults: the mixture's rows)."""
    monkeypatch.setattr(stature_prior, "FORM", form)
    crowd, obs = _crowd_observations(8, 20)
    f, p, r, h = people.initial_camera(obs, crowd.image_size, 1.7)
    ground, ok = people._initial_ground(obs, crowd.image_size, f, p, r, h, 1.7)
    obs, ground = obs.subset(ok), ground[ok]
    motion = people.walking_motion(obs, ground)
    prob = people._Problem(obs, crowd.image_size, 1.7, 0.09, *motion, facing=True)
    rng = np.random.default_rng(0)
    x = np.r_[
        np.log(f), p, r, np.log(h), ground[:, 0], ground[:, 1],
        np.log(1.7) + rng.normal(0, 0.2, obs.n_tracks), rng.normal(0, 0.03, prob.n_face), -0.1,
    ]  # fmt: skip
    exact = jacobian(prob, x, people.FACE_SD, people.K1_PRIOR_SD).toarray()
    numeric = approx_derivative(prob.residuals, x, method="3-point")
    assert np.abs(exact - numeric).max() < 1e-5 * np.abs(numeric).max()


def test_thinning_keeps_every_person_and_walking_neighbours():
    _, obs = _crowd_observations(20, 200)
    assert len(obs) > 3 * MAX_FIT_OBSERVATIONS
    kept = thin(obs, MAX_FIT_OBSERVATIONS)
    assert len(kept) <= 1.1 * MAX_FIT_OBSERVATIONS
    # every person who had observations keeps some (tracks renumbered, so count them)
    assert kept.n_tracks == obs.n_tracks
    # runs of consecutive frames survive, so the walking direction is still measurable
    gaps = [np.diff(np.sort(kept.frame[kept.track == t])) for t in range(kept.n_tracks)]
    assert np.mean(np.concatenate(gaps) == 1) > 0.5


def test_a_long_clip_fits_on_a_bounded_sample_and_agrees_with_a_short_one():
    """600 frames cost the fit no more observations than 40, and give the camera as well."""
    truth_hfov = 36.0
    for frames in (40, 600):
        crowd = simulated_crowd(np.random.default_rng(3), 7.0, 16.5, 3.0, truth_hfov, 20, frames)
        res = self_calibrate(crowd.frames, crowd.image_size)
        assert res.ok, res.reason
        assert res.n_observations <= 1.1 * MAX_FIT_OBSERVATIONS
        assert abs(res.estimate["hfov_deg"] / truth_hfov - 1) < 0.12
        assert abs(res.estimate["pitch_deg"] - 16.5) < 2.5


def test_linearised_bootstrap_spread_shrinks_with_more_people():
    """The people's influence is a real spread: ten times the people, a tighter focal length.
    (With the statures' mixture prior the 5-person spread is 5.7 % of the focal, its error
    5.4 %; with the Gaussian row it was 7.7 %, error 5.3 %; 40 people: 4.0 % either way.)"""
    rel = {}
    for n in (5, 40):
        crowd = simulated_crowd(np.random.default_rng(7), 8.0, 25.0, 0.0, 50.0, n_people=n)
        res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=400)
        assert res.spread["focal_px"] is not None
        rel[n] = res.spread["focal_px"] / res.estimate["focal_px"]
    assert rel[40] < 0.75 * rel[5], rel
