"""The noise-aware predictor: exact positions give constant velocity, the canonical frame turns
with the track, the pipeline hands it each step's noise, and training on noisy real motion
teaches it to smooth."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from mtvideo.model.baselines import constant_velocity
from mtvideo.model.motion_training import (
    MotionSettings,
    NoiseModel,
    ade,
    train_on_motion,
    windows_of,
)
from mtvideo.model.mt import MonoTransmotion
from mtvideo.model.predictor import SIGMA_PER_B, Predictor, PredictorConfig
from mtvideo.pipeline.localize import GroundHistory

torch.set_num_threads(1)

SMALL = dict(d_model=16, n_heads=2, n_local_layers=1, n_global_layers=1, dim_feedforward=32)


def _trained_like(config: PredictorConfig) -> Predictor:
    """A predictor whose output layer is not zero (as after training)."""
    torch.manual_seed(0)
    p = Predictor(config).eval()
    with torch.no_grad():
        p.out.weight.normal_(0, 0.5)
        p.out.bias.normal_(0, 0.5)
    return p


def test_exact_positions_give_constant_velocity_and_noise_opens_the_correction():
    p = _trained_like(PredictorConfig(residual="cv", noise_input=True, **SMALL))
    obs = torch.cumsum(torch.randn(8, 4, 2), 1)
    obs = obs - obs[:, -1:]
    cv = constant_velocity(obs, 6)
    with torch.no_grad():
        torch.testing.assert_close(p(obs, torch.zeros(8, 4)), cv)
        torch.testing.assert_close(p(obs), cv)  # no sigma: exact positions
        noisy = p(obs, torch.full((8, 4), 0.5))
    assert (noisy - cv).abs().max() > 0.05


def test_canonical_frame_turns_the_prediction_with_the_track():
    p = _trained_like(PredictorConfig(residual="cv", noise_input=True, canonical=True, **SMALL))
    obs = torch.tensor([[[-1.8, 0.1], [-1.2, -0.1], [-0.6, 0.05], [0.0, 0.0]]])
    sigma = torch.full((1, 4), 0.3)
    a = 1.1
    rot = torch.tensor([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    with torch.no_grad():
        base = p(obs, sigma)
        turned = p(obs @ rot.T, sigma)
    torch.testing.assert_close(turned, base @ rot.T, atol=1e-5, rtol=1e-5)
    plain = _trained_like(PredictorConfig(residual="cv", noise_input=True, **SMALL))
    with torch.no_grad():
        assert (plain(obs @ rot.T, sigma) - plain(obs, sigma) @ rot.T).abs().max() > 1e-3


def test_mt_predict_passes_sigma_and_checks_its_shape():
    p = _trained_like(PredictorConfig(residual="cv", noise_input=True, **SMALL))
    mt = MonoTransmotion(torch.nn.Identity(), p)
    obs = np.cumsum(np.ones((3, 4, 2), np.float32), axis=1) + 10.0
    exact = mt.predict(obs)
    np.testing.assert_allclose(exact[:, 0], obs[:, -1] + 1.0, atol=1e-5)  # CV from the anchor
    assert np.abs(mt.predict(obs, np.full(3, 0.4)) - exact).max() > 0.05
    np.testing.assert_allclose(mt.predict(obs, np.full((3, 4), 0.4)), mt.predict(obs, [0.4] * 3))
    with pytest.raises(ValueError, match="sigma"):
        mt.predict(obs, np.zeros((3, 2)))


def test_ground_history_keeps_each_steps_sigma():
    h = GroundHistory(fps=2.0, max_gap_s=0.75, forget_after_s=5.0, steps=4, step_s=0.5)
    ids = np.array([7])
    for k in range(4):
        h.add(ids, 0.5 * k, np.array([[k * 0.6, 0.0]]), np.array([0.1 * (k + 1)]))
    xy, sigma, n = h.steps(ids, 1.5)
    assert n[0] == 4
    np.testing.assert_allclose(xy[0, :, 0], [0.0, 0.6, 1.2, 1.8], atol=1e-6)
    np.testing.assert_allclose(sigma[0], [0.1, 0.2, 0.3, 0.4], atol=1e-6)
    # a Laplace scale b on the 2D error: half the errors within b·ln2 <=> sigma = 0.589 b
    rng = np.random.default_rng(0)
    err = np.linalg.norm(rng.normal(0, SIGMA_PER_B, (200_000, 2)), axis=1)
    assert np.median(err) == pytest.approx(math.log(2), rel=0.01)


def test_noise_model_draws_exact_and_correlated_noisy_windows():
    noise = NoiseModel(clean_fraction=0.3, max_correlation=0.7)
    e, sigma = noise.draw(20_000, 4, torch.Generator().manual_seed(0))
    exact = (sigma == 0).all(1)
    assert 0.27 < float(exact.float().mean()) < 0.33
    assert float(e[exact].abs().max()) == 0.0
    level = sigma[~exact].log().mean(1).exp()  # the window's level, up to the per-step jitter
    assert float(level.min()) > 0.01 and float(level.max()) < 2.0
    assert 0.45 < float((level < math.sqrt(0.02 * 1.0)).float().mean()) < 0.55  # log-uniform
    z = (e[~exact] / sigma[~exact][..., None]).reshape(-1, 4, 2)
    lag1 = float((z[:, 1:] * z[:, :-1]).mean())
    assert 0.25 < lag1 < 0.45  # the mean of U(0, 0.7): 0.35


def test_training_on_noisy_real_motion_learns_to_smooth(shared_data):
    eth_ucy = shared_data / "eth_ucy"
    train = windows_of(eth_ucy, ["crowds_zara03"], 4, 6, 0.5)
    val = windows_of(eth_ucy, ["crowds_zara01"], 4, 6, 0.5)[::4]
    p = Predictor(PredictorConfig(residual="cv", noise_input=True, canonical=True, **SMALL))
    before = ade(p, val, 4, 0.3)
    hist = train_on_motion(p, train, val, MotionSettings(steps=300, lr=2e-3, validate_every=100))
    assert hist["best_step"] > 0
    # it starts at the line fit through the noisy steps (about the Kalman baseline) and improves
    assert ade(p, val, 4, 0.3) < 0.97 * before
    assert ade(p, val, 4, 0.0) == pytest.approx(ade(Predictor(p.config), val, 4, 0.0))
