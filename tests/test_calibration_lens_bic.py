"""``people.LENS_BIC``: the lens kept only where it pays for itself against a pinhole fit of the
same people (an option, off by default: on the simulator it did not beat the lens fitted
everywhere, docs/calibration.md)."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.calibration import people, self_calibrate
from mtvideo.synth.simulated_crowd import simulated_crowd


def _k1(monkeypatch, bic: bool, height, pitch, roll, hfov, k1, seed) -> float:
    monkeypatch.setattr(people, "LENS_BIC", bic)
    crowd = simulated_crowd(
        np.random.default_rng(seed), height, pitch, roll, hfov, n_people=30, k1=k1
    )
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
    assert res.ok, res.reason
    return res.estimate["k1"]


@pytest.mark.parametrize(
    ("height", "pitch", "roll", "hfov", "k1", "seed"),
    [(9.5, 25.0, 0.0, 85.0, -0.25, 11), (5.0, 25.0, 0.0, 90.0, -0.3, 14)],
)  # fmt: skip
def test_a_barrel_lens_pays_for_itself(monkeypatch, height, pitch, roll, hfov, k1, seed):
    assert _k1(monkeypatch, True, height, pitch, roll, hfov, k1, seed) == pytest.approx(
        k1, abs=0.15
    )


def test_a_pinhole_keeps_no_lens_it_does_not_need(monkeypatch):
    """The lens fitted everywhere bends this pinhole a little (k1 about −0.017); the lens that
    must pay for itself leaves it a pinhole."""
    camera = (10.0, 30.0, 0.0, 50.0, 0.0, 3)
    assert _k1(monkeypatch, False, *camera) < -0.005
    assert _k1(monkeypatch, True, *camera) == 0.0
