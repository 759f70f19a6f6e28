"""Issue 26, part A, points 8, 10 (``--scheduler``) and 12: every option is refused before the
first frame, in words, with exit 2. Before the fix a bad ``--tracker-option`` was refused only
after the pose stage (``max_age=abc`` as "'>=' not supported between instances of 'str' and
'int'"), ``--scheduler`` without Dask was ignored, and ``--device cuda`` without a GPU exited 1."""

from __future__ import annotations

import pytest
from cli_errors import one_error_line
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.pipeline import process as process_module
from mtvideo.pipeline.settings import ProcessSettings, TrackerSettings

runner = CliRunner()


@pytest.fixture
def no_models(monkeypatch):
    """Loading the networks fails the test: every refusal must come before it."""

    def refuse(*_args, **_kwargs):
        raise AssertionError("the models were loaded before the option was refused")

    monkeypatch.setattr(process_module.Models, "load", refuse)


CASES = [
    ("foo=3", "--tracker-option foo: deepocsort has no such setting"),
    ("max_age=abc", "--tracker-option max_age='abc': must be an integer"),
    ("max_age=-5", "--tracker-option max_age=-5: must be >= 0 (frames)"),
    ("iou_threshold=2", "--tracker-option iou_threshold=2: must be in [0, 1]"),
    ("oru=1", "--tracker-option oru=1: must be true or false"),
    ("min_hits=2.5", "--tracker-option min_hits=2.5: must be an integer"),
]


@pytest.mark.parametrize(("option", "needle"), CASES)
def test_tracker_options_are_refused_before_the_first_frame(
    tmp_path, example_clip, no_models, option, needle
):
    out = tmp_path / "out"
    args = ["process", str(example_clip), "-o", str(out), "--tracker-option", option]
    result = runner.invoke(app, args, terminal_width=400)
    assert result.exit_code == 2, result.output
    assert needle in one_error_line(result)
    assert not out.exists() or not list(out.iterdir())


@pytest.mark.parametrize(("option", "needle"), CASES[:3])
def test_the_settings_refuse_them_too(option, needle):
    from mtvideo.cli.process_options import tracker_options as _tracker_options

    with pytest.raises(InputError, match=needle.split(":")[0]):
        ProcessSettings(tracker=TrackerSettings(options=_tracker_options([option])))


def test_valid_tracker_options_pass():
    settings = TrackerSettings(options={"max_age": 40, "max_age_s": 2, "iou_threshold": 0.25})
    assert settings.kwargs()["max_age"] == 40


def test_scheduler_without_dask_is_refused(tmp_path, example_clip, no_models):
    args = ["process", str(example_clip), "-o", str(tmp_path), "--scheduler", "tcp://h:8786"]
    result = runner.invoke(app, args, terminal_width=400)
    assert result.exit_code == 2, result.output
    assert "--scheduler is only used with --executor dask" in one_error_line(result)


def test_device_cuda_without_a_gpu_is_a_usage_error(tmp_path, example_clip, no_models, monkeypatch):
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    for command in (
        ["process", str(example_clip), "-o", str(tmp_path)],
        ["poses", str(example_clip), "-o", str(tmp_path / "p.jsonl")],
    ):
        result = runner.invoke(app, [*command, "--device", "cuda"], terminal_width=400)
        assert result.exit_code == 2, result.output
        assert "--device cuda: CUDA is not available here" in one_error_line(result)


def test_a_checkpoint_that_is_not_yolo_weights_is_one_line(tmp_path, example_clip):
    """Point 7: Ultralytics took ``notes.txt`` and failed on the first frame, 77 lines."""
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    out = tmp_path / "out"
    args = ["process", str(example_clip), "-o", str(out), "--pose", "yolo", "--checkpoint"]
    result = runner.invoke(app, [*args, str(notes), "--end", "1"], terminal_width=400)
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert line.startswith(f"error: {notes}: not Ultralytics YOLO weights")
    assert not out.exists() or not list(out.iterdir())
