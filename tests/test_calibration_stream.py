"""Every analysed frame's people, gathered in bounded memory (ObservationStream), and why the
pipeline feeds it every frame: a long video's sparsely sampled frames lose the tracks."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mtvideo.calibration import self_calibrate
from mtvideo.calibration.observation_stream import RUN, ObservationStream, stream_of
from mtvideo.calibration.observations import thin
from mtvideo.synth.crowd import draw_cameras, real_crowd

ETH_UCY = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eth_ucy"


@pytest.fixture(scope="module")
def long_crowds():
    """Five simulated cameras, each watching 60 ETH/UCY walkers pass over ten minutes at 7 fps
    (each in view for 8 s): the density of a quiet street."""
    cams = draw_cameras(np.random.default_rng(1), 5, (5, 40), False, 0.5)
    out = []
    for i, cam in enumerate(cams):
        cam = dataclasses.replace(cam, n_people=60)
        crowd = real_crowd(np.random.default_rng([1, i]), cam, str(ETH_UCY), frames=4200, fps=7.0)
        assert crowd is not None
        out.append((cam, crowd))
    return out


def test_the_stream_holds_a_bounded_sample_and_every_person(long_crowds):
    _, crowd = long_crowds[0]
    everything = stream_of(crowd.frames).observations()
    small = ObservationStream(max_stored=200)
    for time_s, people in crowd.frames:
        small.add(time_s, people)
    held = small.observations()
    assert len(everything) > 4 * 200 and small.stride >= 4
    assert len(held) <= 200 + 3 * RUN * everything.n_tracks
    assert held.n_tracks == everything.n_tracks  # every person kept
    # what is held is runs of consecutive observations, as the final thinning takes them
    gaps = [np.diff(held.frame[held.track == t]) for t in range(held.n_tracks)]
    assert np.mean(np.concatenate([g for g in gaps if len(g)]) <= 2) > 0.5
    assert len(thin(held, 150)) <= 1.2 * 150 + RUN * held.n_tracks


def test_every_frame_of_a_long_video_calibrates_where_a_sample_of_100_does_not(long_crowds):
    """What the pipeline did before (the people of 100 frames spread over the video: 6 s apart
    here, too far for the tracks to link) against what it does now (every analysed frame): the
    sample reports cameras 10-40 % off as calibrated, every frame gets them within 6 % (or falls
    back, as the 6° camera of these five does)."""
    every, sampled = [], []
    for cam, crowd in long_crowds:
        for frames, errs in ((crowd.frames, every), (crowd.frames[::42], sampled)):
            res = self_calibrate(frames, crowd.image_size, bootstrap=0)
            if res.ok:
                errs.append(abs(res.estimate["hfov_deg"] / cam.hfov_deg - 1))
    assert len(every) >= 4 and max(every) < 0.06, every
    assert sum(e > 0.1 for e in sampled) >= 2, sampled
