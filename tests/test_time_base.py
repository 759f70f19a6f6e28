"""The model's time base (step, observed and predicted steps) lives in the checkpoint and drives the
pipeline's 2 Hz history and the table's prediction columns; a checkpoint whose time base does not
fit its predictor is refused in one line."""

from __future__ import annotations

import json

import pandas as pd
import torch
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.model import build_model, load_model
from mtvideo.model.checkpoint import checkpoint_payload, save_checkpoint

runner = CliRunner()
SMALL_LOC = {"d_model": 32, "n_heads": 2, "n_layers": 1, "dim_feedforward": 64, "head_hidden": 32}
SMALL_PRED = {
    "obs_len": 3,
    "pred_len": 4,
    "d_model": 32,
    "n_heads": 2,
    "n_local_layers": 1,
    "n_global_layers": 1,
    "dim_feedforward": 64,
}


def _small_model(step_s: float):
    torch.manual_seed(0)
    mt = build_model(localizer_config=SMALL_LOC, predictor_config=SMALL_PRED)
    mt.step_s = step_s
    return mt


def test_the_checkpoints_time_base_drives_the_tables(tmp_path, example_clip, short_poses):
    ckpt = save_checkpoint(tmp_path / "small.pt", _small_model(0.4))
    assert load_model(ckpt).step_s == 0.4
    out = tmp_path / "out"
    args = [
        "process",
        str(example_clip),
        "--poses",
        str(short_poses),
        "--model",
        str(ckpt),
        "--end",
        "3",
        "--no-video",
        "--no-self-calibration",
        "--output",
        str(out),
    ]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    rows = pd.read_csv(out / "campus_walk.tracks.csv")
    assert [c for c in rows.columns if c.startswith("pred") and c.endswith("_x_m")] == [
        f"pred{k}_x_m" for k in range(1, 5)
    ]
    assert rows["n_obs"].max() == 3  # 3 observed steps, 0.4 s apart, fit in 3 s
    assert set(rows.loc[rows["predicted"] == 1, "n_obs"]) == {3}
    assert set(rows["closest_pred_s"].dropna()) <= {0.4, 0.8, 1.2, 1.6}
    summary = json.loads((out / "campus_walk.summary.json").read_text())
    assert summary["counts"]["rows_with_prediction"] > 0


def test_a_time_base_that_does_not_fit_is_refused(tmp_path, example_clip, short_poses):
    payload = checkpoint_payload(_small_model(0.5))
    payload["time_base"]["obs_len"] = 4  # the predictor observes 3
    bad = tmp_path / "bad.pt"
    torch.save(payload, bad)
    args = [
        "process",
        str(example_clip),
        "--poses",
        str(short_poses),
        "--model",
        str(bad),
        "--end",
        "1",
        "--no-video",
        "--output",
        str(tmp_path / "out"),
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "time_base" in lines[0] and "bad.pt" in lines[0]
    assert "Traceback" not in result.output
