"""The statures' mixture prior: its rows are the mixture's negative log-likelihood, children
barely pull on it, the solver minimises it without the robust loss on top, the linearised
bootstrap sees the same cost, and a crowd's children keep their own statures."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix, diags

from mtvideo.calibration import self_calibrate, sparse_lm, stature_prior
from mtvideo.calibration.linearized import robust_scores
from mtvideo.synth.simulated_crowd import simulated_crowd

SD = 0.09 / 1.70  # the adults' spread in log statures (result.STATURE_SD_M / STATURE_MEAN_M)


def _mixture_nll(d: np.ndarray) -> np.ndarray:
    """The mixture's negative log-density, from the two normal densities written out."""
    w, sb = stature_prior.ADULT_SHARE, stature_prior.BROAD_LOG_SD
    adults = w / (SD * math.sqrt(2 * math.pi)) * np.exp(-0.5 * (d / SD) ** 2)
    broad = (1 - w) / (sb * math.sqrt(2 * math.pi)) * np.exp(-0.5 * (d / sb) ** 2)
    return -np.log(adults + broad)


def test_rows_are_the_mixtures_negative_log_likelihood():
    d = np.linspace(-0.6, 0.6, 241)
    r = stature_prior.residual(d, SD)
    assert np.allclose(0.5 * r**2, _mixture_nll(d) - _mixture_nll(np.zeros(1)), atol=1e-12)
    assert np.all(np.sign(r) == np.sign(d))
    # exact at and next to the centre too, where the difference of two logs would cancel
    tiny = np.array([0.0, 1e-12, 1e-8, 1e-4])
    step = 1e-7
    numeric = stature_prior.residual(tiny + step, SD) - stature_prior.residual(tiny - step, SD)
    assert np.allclose(stature_prior.derivative(tiny, SD), numeric / (2 * step), rtol=1e-6)


def _pull(height_m: float) -> float:
    """The row's pull on a person's log stature: d(r²/2)/d log H."""
    d = np.array([math.log(height_m / 1.70)])
    return float(stature_prior.residual(d, SD)[0] * stature_prior.derivative(d, SD)[0])


def test_a_child_pulls_on_the_camera_far_less_than_a_tall_adult():
    """A Gaussian row under soft-L1 pulls a 1.2 m child as hard as a 1.9 m adult (27.6
    against 24.0 per log stature); the mixture's pull redescends."""
    assert abs(_pull(1.2)) < 0.2 * abs(_pull(1.9))
    assert abs(_pull(1.2)) < abs(_pull(1.45)) < abs(_pull(1.55))
    assert _pull(1.9) > 0 > _pull(1.2)


def _gauge_problem(log_h: np.ndarray):
    """One scale parameter ``s`` of a crowd's log statures, tied by the mixture's rows."""

    def fun(x: np.ndarray) -> np.ndarray:
        return stature_prior.residual(log_h + x[0] - math.log(1.70), SD)

    def jac(x: np.ndarray) -> csr_matrix:
        slope = stature_prior.derivative(log_h + x[0] - math.log(1.70), SD)
        return csr_matrix(slope[:, None])

    return fun, jac


def test_the_solver_minimises_the_mixture_itself_on_plain_rows():
    """Plain rows: the crowd's scale is the mixture's maximum-likelihood one (a dense grid);
    with the soft-L1 loss applied once more, it lands elsewhere."""
    rng = np.random.default_rng(4)
    heights = np.r_[rng.normal(1.74, 0.06, 14), 1.15, 1.25, 1.3, 1.35, 1.42]
    log_h = np.log(heights)
    fun, jac = _gauge_problem(log_h)
    box = (np.full(1, -np.inf), np.full(1, np.inf))
    rows = np.arange(len(heights))
    plain = sparse_lm.solve(fun, jac, np.zeros(1), box, "soft_l1", 1.5, plain=rows)
    grid = np.linspace(-0.2, 0.2, 40001)
    nll = [_mixture_nll(log_h + s - math.log(1.70)).sum() for s in grid]
    best = grid[int(np.argmin(nll))]
    assert abs(plain.x[0] - best) < 2e-5
    twice = sparse_lm.solve(fun, jac, np.zeros(1), box, "soft_l1", 1.5)
    assert abs(twice.x[0] - best) > 1e-3


def test_the_bootstrap_scores_see_the_plain_rows_cost():
    """The linearised bootstrap's per-row gradient shares add up to the gradient of the cost
    that the solver minimised, plain rows included."""
    rng = np.random.default_rng(5)
    log_h = np.log(np.r_[rng.normal(1.7, 0.08, 10), 1.2, 1.3])
    fun_prior, jac_prior = _gauge_problem(log_h)
    data = rng.normal(0.0, 3.0, 8)  # robust rows of the same parameter: x - data

    def fun(x: np.ndarray) -> np.ndarray:
        return np.r_[fun_prior(x), x[0] * 20.0 - data]

    def jac(x: np.ndarray) -> csr_matrix:
        return csr_matrix(np.r_[jac_prior(x).toarray()[:, 0], np.full(len(data), 20.0)][:, None])

    plain = np.arange(len(log_h))
    x = np.array([0.03])
    f = fun(x)
    _, _, curv = sparse_lm._loss(f, "soft_l1", 1.5, plain)
    scaled = diags(np.sqrt(curv)) @ jac(x)
    shares = np.asarray(scaled.T @ robust_scores(f, "soft_l1", 1.5, plain)).ravel()
    step = 1e-6
    cost = [sparse_lm._loss(fun(x + s), "soft_l1", 1.5, plain)[0] for s in (step, -step)]
    assert math.isclose(shares[0], (cost[0] - cost[1]) / (2 * step), rel_tol=1e-6)


def test_children_keep_the_statures_their_image_gives_them(monkeypatch):
    """A simulated crowd of 30 with several children (25 %): the Gaussian row drags the
    children's fitted statures towards 1.70 m, the mixture leaves them near the truth; the
    adults' statures move by the scale alone. (The camera's own gain is a crowd average,
    measured on the generalization test, docs/calibration.md, not on one crowd.)"""
    crowd = simulated_crowd(
        np.random.default_rng(1), 7.0, 16.5, 3.0, 36.0, n_people=30, frames=20, child_fraction=0.25
    )
    fitted = {}
    for form in ("gauss", "mixture"):
        monkeypatch.setattr(stature_prior, "FORM", form)
        res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
        assert res.ok, res.reason
        fitted[form] = res.extra["fit"].stature
    # the same tracks in both fits (the prior does not enter the initial camera or the ground)
    assert len(fitted["gauss"]) == len(fitted["mixture"])
    shortest = np.sort(crowd.statures)[:3]
    error = {k: np.abs(np.sort(v)[:3] - shortest).sum() for k, v in fitted.items()}
    assert error["mixture"] < 0.5 * error["gauss"], error
    child = fitted["mixture"] < 1.45
    assert child.sum() >= 2
    assert np.all(fitted["gauss"][child] > fitted["mixture"][child] + 0.01)
    adult = ~child
    ratio = fitted["gauss"][adult] / fitted["mixture"][adult]
    assert np.ptp(ratio) < 0.02, ratio
