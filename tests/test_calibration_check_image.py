"""The check image: horizon where the camera puts it, statures of simulated people at the true
camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mtvideo.calibration.check_image import draw_check_image, person_stature
from mtvideo.calibration.geometry import simple_camera
from mtvideo.synth.simulated_crowd import simulated_crowd


def test_horizon_is_drawn_at_the_cameras_horizon():
    cam = simple_camera(800.0, 5.0, 6.0, 0.0, (640, 480), "test")
    img = draw_check_image(np.full((480, 640, 3), 128, np.uint8), cam)
    v = round(240 - 800 * math.tan(math.radians(6.0)))  # the horizon row of a level-roll camera
    column = img[:, 320].astype(int)
    redness = column[:, 0] - column[:, 2]
    assert abs(int(np.argmax(redness[30:-30])) + 30 - v) <= 2


def test_statures_of_simulated_people_at_the_true_camera():
    crowd = simulated_crowd(np.random.default_rng(3), 6.0, 18.0, 0.0, 60.0, n_people=20,
                            child_fraction=0.0)  # fmt: skip
    found = [
        est[1]
        for _, people in crowd.frames[::5]
        for p in people
        if (est := person_stature(crowd.camera, p)) is not None
    ]
    assert len(found) >= 30
    assert np.median(found) == pytest.approx(np.median(crowd.statures), rel=0.04)
