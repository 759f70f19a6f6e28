"""The shipped MonoTransmotion checkpoint: it loads, gives finite and plausible output on real
OpenPifpaf keypoints (KITTI), meets the project's KITTI bar through the pipeline's keypoint rule,
keeps a localizer of its own for YOLO keypoints, and ``mtvideo evaluate`` on it still gives the
numbers of the results table (``docs/results.json``, written by ``benchmarks/results.py`` from this
same code: a snapshot that catches unintended drift, not an independent check of correctness)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.model import load_model
from mtvideo.model.convert import from_kitti_json

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "mtvideo" / "weights" / "monotransmotion.pt"
RESULTS = json.loads((REPO / "docs" / "results.json").read_text(encoding="utf-8"))
runner = CliRunner()


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _strings(value):
    if isinstance(value, dict):
        for k, v in value.items():
            yield str(k)
            yield from _strings(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _strings(v)
    elif isinstance(value, str):
        yield value


def test_shipped_file_is_small_half_precision_and_names_no_machine_path():
    assert SHIPPED.stat().st_size < 25e6
    payload = torch.load(SHIPPED, map_location="cpu", weights_only=True)
    assert payload["shipped_from"]["storage"] == "float16"
    for part in ("localizer", "predictor"):
        floats = [v for v in payload[part]["state_dict"].values() if v.is_floating_point()]
        assert floats and all(v.dtype == torch.float16 for v in floats)
    meta = {k: v for k, v in payload.items() if k not in ("localizer", "predictor")}
    meta |= {p: {k: v for k, v in payload[p].items() if k != "state_dict"}
             for p in ("localizer", "predictor")}  # fmt: skip
    absolute = re.compile(r"(^|[\s=:'\"])(/(root|work|home|tmp|Users|mnt|opt)/|[A-Z]:\\\\)")
    assert not [s for s in _strings(meta) if absolute.search(s)]


@pytest.fixture(scope="module")
def kitti(shared_data):
    return from_kitti_json(shared_data / "kitti_pifpaf" / "train.json")


def test_real_keypoints_give_finite_plausible_distances(kitti):
    mt = load_model(None)
    loc = mt.localize(np.asarray(kitti.keypoints), np.asarray(kitti.K))
    r_hat = loc.distance_m[:, 0]
    truth = np.linalg.norm(np.asarray(kitti.pos_world)[:, 0] - np.asarray(kitti.cam_center)[:, 0],
                           axis=-1)  # fmt: skip
    assert np.isfinite(r_hat).all() and np.isfinite(loc.sigma_m).all()
    assert (r_hat > 1.0).all() and (r_hat < 80.0).all()
    assert (loc.sigma_m > 0).all()
    heights = loc.box_size_m[:, 0, 0]
    assert 1.3 < np.median(heights) < 2.0
    err = np.abs(r_hat - truth)
    assert np.median(err) < 0.15 * np.median(truth)
    # the distance grows with the true distance: near and far people are told apart
    assert np.corrcoef(r_hat, truth)[0, 1] > 0.9
    # the uncertainty means something: the larger half of sigma has the larger errors
    big = loc.sigma_m[:, 0] > np.median(loc.sigma_m[:, 0])
    assert err[big].mean() > err[~big].mean()
    future = mt.predict(np.array([[[0.0, 0.0], [0.6, 0.0], [1.2, 0.0], [1.8, 0.0]]]))
    assert np.isfinite(future).all() and future[0, -1, 0] > 2.5  # keeps walking forward


def test_kitti_through_the_pipeline_rule_beats_the_bar_and_the_height_prior(kitti):
    """Issue 15's bar: mean |Δr| <= 1.3 m on KITTI train.json through ``process``'s keypoint
    rule (in-sample: the localizer's last stages saw these frames; the out-of-fold number of the
    same recipe is in the results table), below the best single-factor height prior measured by
    the same rule and from every keypoint, with an honest b (half the errors within ln 2 b)."""
    from mtvideo.model.evaluate import evaluate

    result = evaluate(load_model(None), kitti, kp_threshold=0.15)
    err = result.overall.dist_err
    assert err <= 1.3
    assert err < result.baselines["height prior"]["dist_err"]
    assert err < result.baselines["height prior, every keypoint"]["dist_err"]
    assert 0.4 <= result.overall.dist_coverage <= 0.6


def test_yolo_keypoints_get_their_own_localizer():
    payload = torch.load(SHIPPED, map_location="cpu", weights_only=True)
    assert set(payload["backend_localizers"]) == {"yolo"}
    assert load_model(None, backend="yolo").metadata == {"localizer": "yolo"}
    assert load_model(None, backend="openpifpaf").metadata == {"localizer": "default"}


def test_kitti_evaluation_matches_results_json_snapshot(shared_data, tmp_path):
    """Drift snapshot: ``evaluate`` on the KITTI sample, through the pipeline's keypoint rule
    (the default) and from every keypoint, gives the rows recorded in results.json by the same
    code (it guards against unintended changes, it does not show the rows are right)."""
    data = str(shared_data / "kitti_pifpaf" / "train.json")
    for key, extra in (("pipeline rule", []), ("every keypoint", ["--all-keypoints"])):
        out = tmp_path / "kitti.json"
        res = runner.invoke(app, ["evaluate", "--data", data, "--json", str(out), *extra],
                            terminal_width=200)  # fmt: skip
        assert res.exit_code == 0, res.output
        got = json.loads(out.read_text())
        table = RESULTS["kitti"][key]
        assert got["overall"]["dist_err"] == pytest.approx(
            table["shipped localizer"]["overall"], rel=1e-4
        )
        assert got["overall"]["loc_frames"] == RESULTS["kitti"]["instances"]
        prior = got["baselines"]["height prior"]
        assert prior["factor"] == pytest.approx(table["height prior"]["factor"], rel=1e-4)


def test_synthetic_evaluation_matches_results_json_snapshot(tmp_path):
    """Drift snapshot: regenerate the synthetic data set bit for bit from its seed and evaluate
    the shipped file on its test split; the row recorded in results.json by the same code comes
    back (it guards against unintended changes to the generator, model or metrics, not
    correctness)."""
    data = RESULTS["data"]
    ds = tmp_path / "synth"
    res = runner.invoke(app, ["synth", "--out", str(ds), "--n", str(data["n"]),
                              "--seed", str(data["seed"]), "--workers", "2"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert json.loads((ds / "meta.json").read_text())["counts"] == data["counts"]
    out = tmp_path / "synth.json"
    res = runner.invoke(app, ["evaluate", "--data", str(ds), "--split", "test", "--json", str(out),
                              "--threads", "1"], terminal_width=200)  # fmt: skip
    assert res.exit_code == 0, res.output
    got = json.loads(out.read_text())
    row = next(r for r in RESULTS["synthetic"] if r["row"] == "shipped")
    for key in ("loc_ade", "heading_err", "pred_ade", "pred_fde"):
        assert got["overall"][key] == pytest.approx(row["overall"][key], rel=1e-4), key
    for name, m in row["bins"].items():
        assert got["bins"][name]["loc_ade"] == pytest.approx(m["loc_ade"], rel=1e-4, nan_ok=True)


def test_published_tables_match_results_json():
    """The model card and docs/results.md carry exactly the tables of docs/results.json."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("results", REPO / "benchmarks" / "results.py")
    results = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(results)
    md = results._markdown_of(RESULTS)
    assert "| biwi_hotel |" in md and "| pipeline rule |" in md
    for doc in ("docs/model_card.md", "docs/results.md"):
        assert md in (REPO / doc).read_text(encoding="utf-8"), doc


@pytest.mark.parametrize("scene", ["biwi_eth", "biwi_hotel"])
def test_shipped_predictor_does_not_lose_to_the_simple_ones_on_unseen_scenes(shared_data, scene):
    """On the scenes the predictor never saw: from true positions at least as good as constant
    velocity; with 0.3 m of noise at least as good as the Kalman filter."""
    from mtvideo.evaluation.predictor import evaluate_predictors, trajectory_windows

    mt = load_model(None)
    windows = trajectory_windows(shared_data / "eth_ucy" / f"{scene}.txt")
    exact = evaluate_predictors(windows, ("mt", "cv"), 0.0, 0, mt)["predictors"]
    noisy = evaluate_predictors(windows, ("mt", "kalman"), 0.3, 0, mt)["predictors"]
    for key in ("ade_m", "fde_m"):
        assert exact["mt"][key] <= exact["cv"][key] + 1e-6, (key, exact)
        assert noisy["mt"][key] <= noisy["kalman"][key], (key, noisy)
