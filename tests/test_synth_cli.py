"""``mtvideo synth`` on the command line."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from mtvideo.cli.app import app

runner = CliRunner()


def test_help_lists_the_options():
    res = runner.invoke(app, ["synth", "--help"])
    assert res.exit_code == 0
    for opt in ("--out", "--n", "--seed", "--workers", "--eth-ucy", "--real-fraction"):
        assert opt in res.output


def test_synth_writes_a_dataset(tmp_path, shared_data):
    out = tmp_path / "ds"
    args = [
        "synth",
        "--out",
        str(out),
        "--n",
        "120",
        "--seed",
        "3",
        "--workers",
        "1",
        "--eth-ucy",
        str(shared_data / "eth_ucy"),
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    meta = json.loads((out / "meta.json").read_text())
    assert meta["counts"] == {"train": 96, "val": 12, "test": 12} and meta["seed"] == 3
    again = runner.invoke(app, args)  # refuses to overwrite
    assert again.exit_code != 0


def test_synthetic_only_and_custom_split(tmp_path):
    out = tmp_path / "ds"
    res = runner.invoke(
        app, ["synth", "--out", str(out), "--n", "40", "--real-fraction", "0", "--workers", "1"]
    )
    assert res.exit_code == 0, res.output
    meta = json.loads((out / "meta.json").read_text())
    assert all(not v["real_scenes"] for v in meta["splits"].values())
    bad = runner.invoke(
        app, ["synth", "--out", str(tmp_path / "x"), "--n", "5", "--test-scenes", "nowhere"]
    )
    assert bad.exit_code != 0
