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
    kept = kr[..., 2] > 0
    np.testing.assert_array_equal(kr[kept], k[kept])  # what stays is untouched
    assert (kr[~kept] == 0).all()
    assert not (kept & ~(k[..., 2] > 0)).any()
    # over the threshold always stays; under it only as the floor of the 7 most confident
    assert kept[~low & (k[..., 2] > 0)].all()
    rescued = kept & low
    enough = (~low & (k[..., 2] > 0)).sum(-1) >= 7
    assert rescued.any() and not rescued[enough].any()
    assert (kept.sum(-1)[~enough] >= np.minimum(7, (k[..., 2] > 0).sum(-1)[~enough])).all()
    assert low.any() and (kr[low & ~rescued] == 0).all()


def test_kitti_frames_mixed_into_training_and_scored_out_of_fold(shared_data, tmp_path):
    """--extra-data mixes KITTI's frames (and their mirror images) into the localizer's
    training split without the held-out fold; `evaluate --fold` scores exactly that fold."""
    from mtvideo.model import load_checkpoint
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.data import group_folds, write_dataset
    from mtvideo.model.toy import make_toy_dataset

    kitti = shared_data / "kitti_pifpaf" / "train.json"
    root = tmp_path / "toy"
    write_dataset(root, {"train": make_toy_dataset(32, 1), "val": make_toy_dataset(8, 2)})
    out = tmp_path / "l.pt"
    args = ["train", "localizer", "--data", str(root), "--out", str(out), "--epochs", "1",
            "--batch-size", "256", "--threads", "1", "--extra-data", str(kitti),
            "--extra-repeat", "2", "--hold-out-fold", "2/5"]  # fmt: skip
    res = runner.invoke(app, args, terminal_width=200)
    assert res.exit_code == 0, res.output
    folds = group_folds(from_kitti_json(kitti).scene, 5)
    kept = int((folds != 1).sum())
    _, info = load_checkpoint(out)
    data = info["history"][-1]["data"]
    assert data["extra"]["held_out_fold"] == "2/5" and data["extra"]["instances"] == kept
    assert data["extra"]["sequences"] == 2 * 2 * kept and data["n_train"] == 32 + 4 * kept
    frames = []
    for i in range(1, 6):
        js = tmp_path / f"fold{i}.json"
        base = ["evaluate", "--data", str(kitti), "--model", str(out), "--threads", "1"]
        res = runner.invoke(app, [*base, "--fold", f"{i}/5", "--json", str(js)])
        assert res.exit_code == 0, res.output
        doc = json.loads(js.read_text())
        assert doc["fold"] == f"{i}/5"
        frames.append(doc["overall"]["loc_frames"])
    assert frames == np.bincount(folds).tolist() and sum(frames) == 331
    res = runner.invoke(app, ["train", "localizer", "--data", str(root), "--out", str(out),
                              "--overwrite", "--hold-out-fold", "1/5"])  # fmt: skip
    assert res.exit_code != 0 and "--hold-out-fold needs --extra-data" in res.output
    res = runner.invoke(app, ["evaluate", "--data", str(kitti), "--fold", "6/5"])
    assert res.exit_code != 0 and "fold '6/5'" in res.output
