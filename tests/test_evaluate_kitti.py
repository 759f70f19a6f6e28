"""``mtvideo evaluate`` on KITTI through the pipeline's keypoint rule, with the height prior."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.model.evaluate import apply_keypoint_rule, best_scale
from mtvideo.pose.base import model_keypoint_threshold

runner = CliRunner()


def test_best_scale_minimises_the_mean_absolute_error():
    rng = np.random.default_rng(0)
    est = rng.uniform(5, 40, 200)
    truth = 0.87 * est + rng.laplace(0, 1.0, 200)
    s = best_scale(est, truth)
    grid = np.linspace(0.5, 1.2, 7001)
    errs = np.abs(grid[:, None] * est - truth).mean(1)
    assert np.abs(s * est - truth).mean() <= errs.min() + 1e-9
    assert s == pytest.approx(0.87, abs=0.02)


def test_kitti_is_scored_through_the_pipeline_rule(shared_data, tmp_path):
    path = shared_data / "kitti_pifpaf" / "train.json"
    out_rule, out_all = tmp_path / "rule.json", tmp_path / "all.json"
    base = ["evaluate", "--data", str(path), "--threads", "1", "--json"]
    res = runner.invoke(app, [*base, str(out_rule)], terminal_width=200)
    assert res.exit_code == 0, res.output
    assert "≥ 0.15 confidence" in res.output and "height prior" in res.output
    res = runner.invoke(app, [*base, str(out_all), "--all-keypoints"], terminal_width=200)
    assert res.exit_code == 0, res.output
    rule, every = json.loads(out_rule.read_text()), json.loads(out_all.read_text())
    assert rule["kp_threshold"] == model_keypoint_threshold("openpifpaf")
    assert rule["keypoint_rule"] == "openpifpaf" and every["keypoint_rule"] == "all"
    r, a = rule["overall"], every["overall"]
    assert r["loc_frames"] == a["loc_frames"] == 331
    assert r["dist_err"] != a["dist_err"]  # the rule changes what the localizer sees
    assert 0 < r["dist_rel_err"] < 100 and 0 <= r["dist_coverage"] <= 1
    prior = every["baselines"]["height prior"]
    assert 0.5 < prior["factor"] < 1.2
    assert prior["dist_err"] <= prior["dist_err_unscaled"]
    assert set(rule["baselines"]) == {"height prior", "height prior, every keypoint"}
    assert rule["baselines"]["height prior, every keypoint"] == prior


def test_keypoint_rule_zeroes_low_confidence_keypoints(shared_data):
    from mtvideo.model.convert import from_kitti_json

    data = from_kitti_json(shared_data / "kitti_pifpaf" / "train.json")
    ruled = apply_keypoint_rule(data, 0.15)
    k, kr = np.asarray(data.keypoints), np.asarray(ruled.keypoints)
    low = k[..., 2] < 0.15
    assert low.any() and (kr[low] == 0).all()
    np.testing.assert_array_equal(kr[~low], k[~low])
