"""Predictors on real pedestrian trajectories from true positions (ETH/UCY ``frame ped x y``).

Each pedestrian is resampled to 2 Hz by linear interpolation in time
(:func:`mtvideo.synth.trajectories.resample`), every window of 4 observed + 6 future steps is
scored, and the observed steps optionally get Gaussian noise of ``noise_sigma`` metres per axis
(seeded), the future stays true. ADE is over the 6 future steps, FDE at the last (3 s ahead).
The MT predictor is told the noise level (0 for true positions), as the pipeline tells it each
position's uncertainty; the rule baselines take none.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from mtvideo.errors import InputError
from mtvideo.model.baselines import KalmanPredictor, constant_velocity
from mtvideo.synth.trajectories import read_scene, resample

OBS, PRED, DT = 4, 6, 0.5
PREDICTORS = ("mt", "cv", "kalman")


def trajectory_windows(path: str | Path) -> np.ndarray:
    """(M, 10, 2) every 2 Hz window of 4 + 6 steps of every pedestrian of one file."""
    path = Path(path)
    if not path.is_file():
        raise InputError("trajectory file not found", path)
    wins = []
    for track in read_scene(path):
        xy = resample(track, DT)
        for s in range(len(xy) - OBS - PRED + 1):
            wins.append(xy[s : s + OBS + PRED])
    return np.stack(wins) if wins else np.zeros((0, OBS + PRED, 2))


def predict(name: str, obs: np.ndarray, model=None, noise_sigma: float = 0.0) -> np.ndarray:
    """(N, 4, 2) world positions → (N, 6, 2) with predictor ``name`` (``model`` for "mt", told
    that the observed positions carry ``noise_sigma`` metres of noise per axis)."""
    if name == "mt":
        sigma = np.full(obs.shape[:2], noise_sigma, np.float32)
        return np.asarray(model.predict(obs.astype(np.float32), sigma), np.float64)
    anchor = obs[:, -1:]
    rel = torch.as_tensor(obs - anchor, dtype=torch.float64)
    with torch.no_grad():
        out = constant_velocity(rel, PRED) if name == "cv" else KalmanPredictor()(rel)
    return out.numpy() + anchor


def evaluate_predictors(
    windows: np.ndarray,
    names: tuple[str, ...] = PREDICTORS,
    noise_sigma: float = 0.0,
    seed: int = 0,
    model=None,
    batch: int = 4096,
) -> dict:
    """``{"predictors": {name: {"ade_m", "fde_m", "windows"}}, ...}`` on the same windows."""
    obs = windows[:, :OBS].copy()
    future = windows[:, OBS:]
    if noise_sigma > 0:
        obs += np.random.default_rng(seed).normal(0.0, noise_sigma, obs.shape)
    out: dict = {}
    for name in names:
        if not len(windows):
            out[name] = {"ade_m": math.nan, "fde_m": math.nan, "windows": 0}
            continue
        pred = np.concatenate(
            [
                predict(name, obs[i : i + batch], model, noise_sigma)
                for i in range(0, len(obs), batch)
            ]
        )
        err = np.linalg.norm(pred - future, axis=-1)
        out[name] = {
            "ade_m": float(err.mean()),
            "fde_m": float(err[:, -1].mean()),
            "windows": len(windows),
        }
    return {"predictors": out, "noise_sigma_m": noise_sigma, "seed": seed}
