"""Short clips: the self-calibration widens its intervals by how long the people are seen
(``selfcal.SHORT_TRACK_S``), on simulated cameras with real ETH/UCY walkers."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.calibration import self_calibrate, selfcal
from mtvideo.synth.crowd import CrowdCamera, real_crowd

#: A camera that calibrates on 12 frames as on 40: 8 m high, pitched 25°, 55° wide, 20 people.
CAMERA = CrowdCamera(8.0, 25.0, 1.0, 55.0, 0.0, 20)


def _fit(shared_data, frames: int, fps: float):
    crowd = real_crowd(
        np.random.default_rng(3), CAMERA, str(shared_data / "eth_ucy"), frames=frames, fps=fps
    )
    return self_calibrate(crowd.frames, crowd.image_size, bootstrap=100)


@pytest.mark.parametrize(("frames", "fps"), [(12, 7.0), (40, 2.0)])
def test_spreads_widen_by_the_seconds_the_walkers_are_seen(shared_data, monkeypatch, frames, fps):
    res = _fit(shared_data, frames, fps)
    assert res.ok, res.reason
    # everyone walks through the whole clip (12 frames at 7 fps: 11/7 s), or for 8 s of 40 frames
    span = min(frames - 1, round(8 * fps) - 1) / fps
    assert res.extra["track_seconds"] == pytest.approx(span, abs=1.0 / fps)
    t0 = selfcal.SHORT_TRACK_S
    monkeypatch.setattr(selfcal, "SHORT_TRACK_S", 0.0)
    bare = _fit(shared_data, frames, fps)
    assert bare.estimate == res.estimate  # only the spreads change
    ratio = res.spread["pitch_deg"] / bare.spread["pitch_deg"]
    expected = np.sqrt(1 + (t0 / res.extra["track_seconds"]) ** 2)
    assert ratio == pytest.approx(expected, rel=1e-6)
    if frames == 12:
        assert ratio > 1.1  # a 1.6 s clip: 14 % wider
    else:
        assert ratio < 1.01  # the default test's 7.5 s tracks: nearly unchanged
