"""The Kalman baseline predictor runs filterpy's filter and gives the batched filter's numbers."""

from __future__ import annotations

import numpy as np
import torch
from filterpy.kalman import KalmanFilter

from mtvideo.evaluation.predictor import OBS, trajectory_windows
from mtvideo.model.baselines import KalmanPredictor, RuleConfig, cv_kalman_filter

torch.set_num_threads(1)


def batched_reference(obs_rel: torch.Tensor, c: RuleConfig) -> torch.Tensor:
    """The textbook filter written out batched in torch (covariance update P = (I - KH) P),
    independent of filterpy: the predictor this project had before it used filterpy."""
    B, dt, dtype = obs_rel.shape[0], c.dt, obs_rel.dtype
    F = torch.eye(4, dtype=dtype)
    F[0, 2] = F[1, 3] = dt
    G = torch.tensor([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]], dtype=dtype)
    Q = G @ G.T * c.accel_std**2
    H = torch.eye(2, 4, dtype=dtype)
    R = torch.eye(2, dtype=dtype) * c.meas_std**2
    x = torch.cat([obs_rel[:, 0], (obs_rel[:, 1] - obs_rel[:, 0]) / dt], -1)
    P0 = torch.diag(torch.tensor([1.0, 1.0, 2.0 / dt**2, 2.0 / dt**2], dtype=dtype))
    P = (P0 * c.meas_std**2).expand(B, 4, 4)
    for t in range(1, obs_rel.shape[1]):
        x = x @ F.T
        P = F @ P @ F.T + Q
        K = P @ H.T @ torch.linalg.inv(H @ P @ H.T + R)
        x = x + (K @ (obs_rel[:, t] - x @ H.T)[..., None])[..., 0]
        P = (torch.eye(4, dtype=dtype) - K @ H) @ P
    out = []
    for _ in range(c.pred_len):
        x = x @ F.T
        out.append(x[:, :2])
    return torch.stack(out, 1)


def hotel_observations(shared_data) -> torch.Tensor:
    """The observed 4 steps of every 2 Hz window of BIWI Hotel, relative to the last one."""
    obs = trajectory_windows(shared_data / "eth_ucy" / "biwi_hotel.txt")[:, :OBS]
    return torch.as_tensor(obs - obs[:, -1:], dtype=torch.float64)


def test_kalman_matches_the_batched_filter_on_eth_ucy_windows(shared_data):
    rel = hotel_observations(shared_data)
    assert rel.shape[0] > 2000
    noisy = rel + torch.as_tensor(np.random.default_rng(0).normal(0, 0.3, rel.shape))
    tuned = RuleConfig(pred_len=8, dt=0.4, accel_std=0.3, meas_std=0.2)
    for obs, config in ((rel, RuleConfig()), (noisy, RuleConfig()), (noisy, tuned)):
        out = KalmanPredictor(config)(obs)
        assert out.shape == (obs.shape[0], config.pred_len, 2) and out.dtype == torch.float64
        np.testing.assert_allclose(out, batched_reference(obs, config), rtol=0, atol=1e-6)
    # float32 in, float32 out; the float64 filter inside keeps it within float32 rounding
    out32 = KalmanPredictor()(rel.float())
    assert out32.dtype == torch.float32
    np.testing.assert_allclose(out32, batched_reference(rel, RuleConfig()), rtol=0, atol=1e-5)


def test_kalman_is_filterpys_filter(shared_data):
    """One track through filterpy's own predict/update calls gives the predictor's output."""
    rel = hotel_observations(shared_data)[:50]
    config = RuleConfig()
    kf = cv_kalman_filter(config)
    assert isinstance(kf, KalmanFilter) and kf.dim_x == 4 and kf.dim_z == 2
    out = KalmanPredictor(config)(rel).numpy()
    for track, pred in zip(rel.numpy(), out, strict=True):
        kf = cv_kalman_filter(config)
        kf.x = np.r_[track[0], (track[1] - track[0]) / config.dt][:, None]
        for z in track[1:]:
            kf.predict()
            kf.update(z)
        for k in range(config.pred_len):
            kf.predict()
            np.testing.assert_allclose(pred[k], kf.x[:2, 0], rtol=0, atol=1e-12)
