"""``--ground-distance``: a known length on the ground scales the self-calibration (simulated
cameras), its angles stay, and bad values are refused in one line naming the option."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from mtvideo.calibration import self_calibrate
from mtvideo.calibration.ground_distance import GroundDistance, parse_ground_distance
from mtvideo.cli import app
from mtvideo.errors import InputError
from mtvideo.synth.simulated_crowd import simulated_crowd

#: (height, pitch, roll, hfov, seed)
CAMERAS = [(7.0, 16.5, 3.0, 36.0, 1), (10.0, 30.0, 0.0, 50.0, 3), (5.0, 20.0, 2.0, 60.0, 8),
           (8.0, 25.0, 0.0, 50.0, 7), (6.0, 20.0, 2.0, 55.0, 26)]  # fmt: skip
#: Ground pixels (1280×720) whose pairwise distances are scored.
PROBES = np.array([[200.0, 700.0], [1100.0, 680.0], [640.0, 500.0], [300.0, 450.0], [900, 420]])


def _anchor_on_truth(crowd, u1v1, u2v2) -> GroundDistance:
    xy, hit = crowd.camera.ground_point(np.array([u1v1, u2v2], dtype=np.float64))
    assert hit.all()
    return GroundDistance(*u1v1, *u2v2, float(np.linalg.norm(xy[1] - xy[0])))


def _distances(camera) -> np.ndarray:
    xy, hit = camera.ground_point(PROBES)
    assert hit.all()
    return np.array([np.linalg.norm(xy[i] - xy[j]) for i in range(5) for j in range(i + 1, 5)])


def test_ground_distance_fixes_the_scale_and_keeps_the_angles():
    """Median distance error over the cameras within 2 % (the statures alone: 5 %), each camera
    better than without the anchor."""
    errors = {"plain": [], "anchored": []}
    for height, pitch, roll, hfov, seed in CAMERAS:
        crowd = simulated_crowd(np.random.default_rng(seed), height, pitch, roll, hfov, 20)
        gd = _anchor_on_truth(crowd, (300.0, 650.0), (1000.0, 600.0))
        truth = _distances(crowd.camera)
        plain = self_calibrate(crowd.frames, crowd.image_size)
        anchored = self_calibrate(crowd.frames, crowd.image_size, ground_distance=gd)
        assert plain.ok and anchored.ok, (plain.reason, anchored.reason)
        for key in ("hfov_deg", "pitch_deg", "roll_deg", "k1"):
            assert anchored.estimate[key] == plain.estimate[key]
        xy, _ = anchored.camera().ground_point(gd.pixels)
        assert np.linalg.norm(xy[1] - xy[0]) == pytest.approx(gd.metres, rel=1e-6)
        assert anchored.describe()["ground_distance"]["metres"] == gd.metres
        for name, res in (("plain", plain), ("anchored", anchored)):
            errors[name].append(np.median(np.abs(_distances(res.camera()) / truth - 1)))
    plain, anchored = np.array(errors["plain"]), np.array(errors["anchored"])
    assert np.all(anchored < plain), errors
    assert np.median(anchored) <= 0.02, errors


@pytest.mark.parametrize(
    ("value", "words"),
    [("1,2,3", "five numbers"), ("1,2,3,4,x", "five numbers"), ("1,2,300,400,0", "> 0"),
     ("5,5,5,5,2", "same pixel")],
)  # fmt: skip
def test_bad_values_are_refused_in_words(value, words):
    with pytest.raises(InputError, match=words):
        parse_ground_distance(value)


def test_calibrate_refuses_a_point_outside_the_image(example_clip, tmp_path):
    args = ["calibrate", str(example_clip), "-o", str(tmp_path / "c.json"),
            "--ground-distance", "100,500,900,500,5"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    assert "--ground-distance: point 2 (900, 500) lies outside the 768×576 image" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "c.json").exists()
