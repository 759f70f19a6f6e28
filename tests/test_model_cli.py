"""``mtvideo train {localizer,predictor,joint}`` and ``mtvideo evaluate`` end to end."""

from __future__ import annotations

import json

import pytest
import torch
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.model import load_checkpoint
from mtvideo.model.data import write_dataset
from mtvideo.model.toy import make_toy_dataset

runner = CliRunner()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("data") / "toy"
    splits = {"train": make_toy_dataset(48, 1), "val": make_toy_dataset(16, 2),
              "test": make_toy_dataset(16, 3)}  # fmt: skip
    write_dataset(root, splits, meta={"generator": "toy", "seed": [1, 2, 3]})
    return root


@pytest.fixture(scope="module")
def trained(dataset, tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("ckpt")
    common = ["--data", str(dataset), "--epochs", "1", "--threads", "1"]
    steps = [
        ["train", "localizer", *common, "--out", str(out / "l.pt"), "--batch-size", "16"],
        ["train", "predictor", *common, "--out", str(out / "t.pt"), "--init", str(out / "l.pt")],
        ["train", "joint", *common, "--out", str(out / "lt.pt"), "--init", str(out / "t.pt")],
    ]
    for args in steps:
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output
    return out


def test_training_stages_record_config_and_data(trained, dataset):
    _, info = load_checkpoint(trained / "lt.pt")
    stages = [h["stage"] for h in info["history"]]
    assert stages == ["localizer", "predictor", "joint"]
    last = info["history"][-1]
    assert last["data"]["meta"]["generator"] == "toy"
    assert last["data"]["n_train"] == 48 and last["data"]["n_val"] == 16
    assert last["settings"]["w_loc"] > 0 and last["settings"]["target"] == "truth"
    assert info["localizer"]["config"]["d_model"] == 256


def test_help_of_every_command():
    for args in (["train", "--help"], ["train", "localizer", "--help"],
                 ["train", "predictor", "--help"], ["train", "joint", "--help"],
                 ["evaluate", "--help"]):  # fmt: skip
        res = runner.invoke(app, args)
        assert res.exit_code == 0, res.output


def test_user_errors(trained, dataset, tmp_path):
    res = runner.invoke(app, ["train", "localizer", "--data", str(dataset), "--out",
                              str(trained / "l.pt")])  # fmt: skip
    assert res.exit_code != 0 and "already exists" in res.output
    res = runner.invoke(app, ["train", "predictor", "--data", str(tmp_path), "--out",
                              str(tmp_path / "x.pt"), "--init", str(trained / "l.pt")])  # fmt: skip
    assert res.exit_code != 0 and "not a dataset folder" in res.output
    res = runner.invoke(app, ["train", "joint", "--data", str(dataset), "--out",
                              str(tmp_path / "x.pt"), "--init", str(trained / "t.pt"),
                              "--w-loc", "0"])  # fmt: skip
    assert res.exit_code != 0 and "--w-loc must be > 0" in res.output


def test_evaluate_toy_test_split(trained, dataset, tmp_path):
    out = tmp_path / "metrics.json"
    res = runner.invoke(app, ["evaluate", "--data", str(dataset), "--model", str(trained / "lt.pt"),
                              "--json", str(out)], terminal_width=200)  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "loc ADE" in res.output and "10-20 m" in res.output and "heading" in res.output
    metrics = json.loads(out.read_text())
    assert metrics["overall"]["pred_sequences"] > 0
    assert metrics["overall"]["heading_steps"] > 0
    assert 0.0 <= metrics["overall"]["heading_err"] <= 180.0
    res = runner.invoke(app, ["evaluate", "--data", str(dataset), "--model", str(trained / "lt.pt"),
                              "--predictor", "kalman"])  # fmt: skip
    assert res.exit_code == 0, res.output


def test_evaluate_kitti_train_json_as_single_frames(trained, shared_data, tmp_path):
    path = shared_data / "kitti_pifpaf" / "train.json"
    out = tmp_path / "kitti.json"
    res = runner.invoke(app, ["evaluate", "--data", str(path), "--model", str(trained / "l.pt"),
                              "--json", str(out)])  # fmt: skip
    assert res.exit_code == 0, res.output
    m = json.loads(out.read_text())
    assert m["overall"]["loc_frames"] == 331 and m["overall"]["pred_sequences"] == 0
    assert sum(b["loc_frames"] for b in m["bins"].values()) == 331


def test_each_stage_trains_with_its_defaults_and_the_given_options(trained):
    """The options, declared once (cli/train_options.py), reach TrainSettings per stage."""
    from dataclasses import replace

    from mtvideo.model.train import STAGE_DEFAULTS

    _, info = load_checkpoint(trained / "lt.pt")
    given = {"localizer": {"epochs": 1, "batch_size": 16}, "predictor": {"epochs": 1}}
    given["joint"] = given["predictor"]
    for record in info["history"]:
        stage = record["stage"]
        want = replace(STAGE_DEFAULTS[stage], **given[stage]).to_dict()
        assert record["settings"] == want, stage


def test_predictor_target_option_is_the_settings_string(dataset, trained, tmp_path):
    out = tmp_path / "t.pt"
    common = ["--data", str(dataset), "--out", str(out), "--init", str(trained / "l.pt")]
    options = ["--epochs", "1", "--threads", "1", "--target", "truth", "--clean-fraction", "0.25"]
    args = ["train", "predictor", *common, *options, "--lr", "0.0003"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    settings = load_checkpoint(out)[1]["history"][-1]["settings"]
    assert settings["target"] == "truth" and type(settings["target"]) is str
    assert settings["clean_fraction"] == 0.25 and settings["lr"] == 0.0003
