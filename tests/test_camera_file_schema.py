"""Camera files checked against their schema (``mtvideo.camera_file.CameraFile``): the cases the
hand-written checks let through, each refused in one line that names the file and the key, and
the forms that stay accepted."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_errors import one_error_line
from typer.testing import CliRunner

from mtvideo.camera import Camera
from mtvideo.cli import app
from mtvideo.errors import InputError

K = [[800.0, 0.0, 384.0], [0.0, 800.0, 288.0], [0.0, 0.0, 1.0]]
SIMPLE = {"height_m": 7.0, "pitch_deg": 16.5, "roll_deg": 0.0}


def _write(tmp_path, content: dict):
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(content))
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        # K[1][0] is not read by the projection: a non-zero one made rays and pixels disagree
        ({"K": [[800, 0, 384], [5, 800, 288], [0, 0, 1]]}, r"key 'K' is not an intrinsics matrix"),
        # true read as 1.0, "800" as 800.0: neither is a number in JSON
        ({"K": [[True, 0, 384], [0, 800, 288], [0, 0, 1]]}, r"key 'K' must hold numbers"),
        ({"K": [["800", 0, 384], [0, 800, 288], [0, 0, 1]]}, r"key 'K' must hold numbers"),
        # 768.5 was cut to 768, true read as 1 pixel
        ({"image_size": [768.5, 576]}, r"key 'image_size' must be \[width, height\] in whole"),
        ({"image_size": [True, 576]}, r"key 'image_size' must hold numbers"),
        # two rows of two were flattened into four coefficients
        ({"dist": [[0.1, 0.2], [0.0, 0.0]]}, r"key 'dist' must be OpenCV's 4, 5, 8, 12 or 14"),
    ],
)
def test_the_schema_refuses_what_the_old_checks_let_through(tmp_path, change, message):
    path = _write(tmp_path, {"K": K, **SIMPLE, **change})
    with pytest.raises(InputError, match=message) as info:
        Camera.from_file(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text


def test_whole_pixel_counts_and_opencv_rows_stay_accepted(tmp_path):
    """What the schema must not refuse: 768.0 pixels, ``dist`` as OpenCV's one row."""
    path = _write(
        tmp_path,
        {"K": K, **SIMPLE, "image_size": [768.0, 576], "dist": [[-0.1, 0.01, 0.0, 0.0, 0.001]]},
    )
    cam = Camera.from_file(path, (768, 576))
    assert cam.image_size == (768, 576) and isinstance(cam.image_size[0], int)
    np.testing.assert_array_equal(cam.dist, [-0.1, 0.01, 0.0, 0.0, 0.001])


def test_process_refuses_a_skewed_intrinsics_row_in_one_line(tmp_path, example_clip):
    path = _write(tmp_path, {"K": [[800, 0, 384], [5, 800, 288], [0, 0, 1]], **SIMPLE})
    out = tmp_path / "out"
    args = ["process", str(example_clip), "--camera", str(path), "-o", str(out), "--no-video"]
    result = CliRunner().invoke(app, args, terminal_width=300)
    assert result.exit_code == 2, result.output
    line = one_error_line(result)
    assert line.startswith(f"error: {path}: key 'K' is not an intrinsics matrix")
    assert not out.exists() or not list(out.iterdir())
