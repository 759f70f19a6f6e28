"""The command line's shape: --help, --version, doctor, and the console script."""

from __future__ import annotations

import subprocess
import sys

from typer.testing import CliRunner

from mtvideo import __version__
from mtvideo.cli import app

runner = CliRunner()


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"mtvideo {__version__}"


def test_help_lists_commands():
    result = runner.invoke(app, ["--help"], terminal_width=200)
    assert result.exit_code == 0
    for command in ("info", "doctor"):
        assert command in result.stdout


def test_every_command_has_help():
    import typer.main

    group = typer.main.get_command(app)
    for name in group.list_commands(None):
        result = runner.invoke(app, [name, "--help"], terminal_width=200)
        assert result.exit_code == 0, (name, result.output)
        assert "Usage" in result.stdout


def test_doctor_runs_and_reports():
    """On a machine set up by scripts/setup.sh everything the main job needs is there."""
    result = runner.invoke(app, ["doctor"], terminal_width=200)
    assert "torch" in result.stdout and "PyAV" in result.stdout
    assert result.exit_code == 0, result.output
    line = next(x for x in result.stdout.splitlines() if "MonoTransmotion weights" in x)
    assert " ok " in line and "float16" in line


def test_doctor_fails_on_a_broken_checkpoint(tmp_path, monkeypatch):
    import mtvideo.model.checkpoint as checkpoint

    junk = tmp_path / "monotransmotion.pt"
    junk.write_bytes(b"not a checkpoint")
    monkeypatch.setattr(checkpoint, "default_weights_path", lambda: junk)
    result = runner.invoke(app, ["doctor"], terminal_width=250)
    assert result.exit_code == 1
    line = next(x for x in result.stdout.splitlines() if "MonoTransmotion weights" in x)
    assert "missing" in line and "cannot read" in " ".join(result.stdout.split())


def test_console_script_error_is_one_line(tmp_path):
    missing = tmp_path / "nope.mp4"
    proc = subprocess.run(
        [sys.executable, "-m", "mtvideo", "info", str(missing)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [f"error: {missing}: no such file"]
