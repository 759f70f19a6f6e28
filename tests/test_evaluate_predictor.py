"""``mtvideo evaluate-predictor`` on real ETH/UCY trajectories (and a straight walk)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.evaluation.predictor import trajectory_windows

runner = CliRunner()


def run(*args) -> dict:
    res = runner.invoke(app, ["evaluate-predictor", *map(str, args), "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_straight_walk_is_predicted_exactly_by_constant_velocity(tmp_path):
    # one person at 1.3 m/s for 20 annotations (0.4 s apart, frame ids step by 10)
    lines = [f"{10 * k}\t1.0\t{1.3 * 0.4 * k:.6f}\t2.0" for k in range(20)]
    path = tmp_path / "walk.txt"
    path.write_text("\n".join(lines) + "\n")
    # 7.6 s resampled at 2 Hz: 16 steps, 16 - 10 + 1 windows
    assert len(trajectory_windows(path)) == 7
    r = run(path, "--predictor", "cv")["predictors"]
    assert list(r) == ["cv"] and r["cv"]["windows"] == 7
    assert r["cv"]["ade_m"] == pytest.approx(0.0, abs=1e-9)


def test_hotel_noise_hurts_constant_velocity_more_than_kalman(shared_data):
    hotel = shared_data / "eth_ucy" / "biwi_hotel.txt"
    clean = run(hotel)["predictors"]
    assert set(clean) == {"mt", "cv", "kalman"}
    n = clean["cv"]["windows"]
    assert n > 1000 and all(v["windows"] == n for v in clean.values())
    assert all(np.isfinite([v["ade_m"], v["fde_m"]]).all() for v in clean.values())
    noisy = run(hotel, "--predictor", "cv", "--noise-sigma", 0.3, "--seed", 1)["predictors"]
    noisy_kf = run(hotel, "--predictor", "kalman", "--noise-sigma", 0.3, "--seed", 1)
    assert noisy["cv"]["ade_m"] > 2 * clean["cv"]["ade_m"]
    assert noisy_kf["predictors"]["kalman"]["ade_m"] < noisy["cv"]["ade_m"]
    again = run(hotel, "--predictor", "cv", "--noise-sigma", 0.3, "--seed", 1)["predictors"]
    other = run(hotel, "--predictor", "cv", "--noise-sigma", 0.3, "--seed", 2)["predictors"]
    assert again == noisy and other["cv"]["ade_m"] != noisy["cv"]["ade_m"]


def test_bad_trajectory_file_is_a_one_line_error(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("1 2 3\n")
    res = runner.invoke(app, ["evaluate-predictor", str(path)])
    assert res.exit_code == 2 and "bad.txt" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["evaluate-predictor", str(tmp_path / "none.txt")])
    assert res.exit_code == 2 and "not found" in res.output
