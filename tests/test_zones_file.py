"""Issue 28: bad zone files are refused in one line that names the shape and the problem,
exit 2, before any model loads and without touching earlier outputs."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from mtvideo.cli import app

runner = CliRunner()

#: a level camera for the example clip's 768×576 frames: the top of the image is sky
LEVEL_CAMERA = {
    "K": [[800.0, 0.0, 384.0], [0.0, 800.0, 288.0], [0.0, 0.0, 1.0]],
    "height_m": 2.0,
    "pitch_deg": 5.0,
    "roll_deg": 0.0,
}
SQUARE = [[300, 300], [400, 300], [400, 400], [300, 400]]


def _write(tmp_path, zones=(), lines=(), name="zones.json"):
    path = tmp_path / name
    path.write_text(json.dumps({"zones": list(zones), "lines": list(lines)}))
    return path


def _one_error_line(result) -> str:
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in result.output
    return lines[0]


@pytest.mark.parametrize(
    ("zones", "lines", "needle"),
    [
        ([{"name": "kiosk", "units": "px", "points": [[1, 1], [5, 5]]}], [],
         "zone 'kiosk': a polygon needs at least 3 points, got 2"),
        ([{"name": "bow", "points": [[0, 0], [4, 4], [4, 0], [0, 4]]}], [],
         "zone 'bow' intersects itself (edges 1 and 3)"),
        ([{"name": "hole", "points": [[0, 0], [float("nan"), 1], [1, 1]]}], [],
         "zone 'hole': point 2 is not a finite number"),
        ([], [{"name": "gate", "units": "px", "points": [[100, 100], [900, 100]]}],
         "line 'gate': point 2 (900, 100) is outside the 768×576 image"),
        ([{"name": "sky", "units": "px", "points": [[100, 50], [600, 50], [600, 400]]}], [],
         "zone 'sky': point 1 (pixel 100, 50) is not on the ground: it is above the horizon"),
        ([], [{"name": "one", "points": [[0, 0]]}], "line 'one': a line needs at least 2 points"),
        ([{"name": "a", "points": SQUARE}], [{"name": "a", "points": [[0, 0], [1, 1]]}],
         "the name 'a' is used twice"),
    ],
)  # fmt: skip
def test_bad_zones_are_refused_in_one_line(tmp_path, example_clip, zones, lines, needle):
    zones_file = _write(tmp_path, zones, lines)
    camera = tmp_path / "level.json"
    camera.write_text(json.dumps(LEVEL_CAMERA))
    out = tmp_path / "out"
    out.mkdir()
    earlier = out / "campus_walk.zones.csv"
    earlier.write_text("zone\nkept\n")
    result = runner.invoke(
        app,
        ["-q", "process", str(example_clip), "-o", str(out), "--zones", str(zones_file),
         "--camera", str(camera), "--pose", "yolo", "--end", "0.3", "--no-video"],
        terminal_width=200,
    )  # fmt: skip
    line = _one_error_line(result)
    assert str(zones_file) in line and needle in line, line
    assert earlier.read_text() == "zone\nkept\n"
    assert sorted(p.name for p in out.iterdir()) == ["campus_walk.zones.csv"]


def test_evaluate_zones_refuses_a_bad_file_too(tmp_path):
    zones_file = _write(tmp_path, [{"name": "kiosk", "points": [[1, 1], [5, 5]]}])
    missing = tmp_path / "none.csv"
    result = runner.invoke(
        app, ["evaluate-zones", str(zones_file), str(missing), str(missing)], terminal_width=200
    )
    assert "zone 'kiosk': a polygon needs at least 3 points, got 2" in _one_error_line(result)


def test_an_edited_zones_file_redoes_the_video(tmp_path):
    """The manifest records the zones file's content, as it records the camera file's."""
    from mtvideo.pipeline.settings import ProcessSettings, ZoneSettings

    path = _write(tmp_path, [{"name": "a", "points": SQUARE}])
    settings = ProcessSettings(zones=ZoneSettings(file=path))
    before = settings.input_digests()["zones"]
    assert before is not None and settings.input_digests()["zones"] == before
    _write(tmp_path, [{"name": "a", "points": SQUARE[::-1]}])
    assert settings.input_digests()["zones"] != before
