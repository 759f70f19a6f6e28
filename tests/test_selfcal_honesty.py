"""No false confidence on thin evidence (simulated cameras): short clips, few people and people
who do not move either fall back with one line or report intervals that hold the truth."""

from __future__ import annotations

import numpy as np

from mtvideo.calibration import self_calibrate, simple_pose_of
from mtvideo.calibration.geometry import hfov_from_focal
from mtvideo.synth.simulated_crowd import simulated_crowd

#: (people, frames, seed, frozen): few people, a few frames, and a crowd that stands still.
THIN = [(5, 40, 21, False), (5, 40, 22, False), (20, 6, 23, False), (20, 6, 24, False),
        (10, 12, 25, False), (20, 40, 26, True)]  # fmt: skip


def _truth(crowd) -> dict[str, float]:
    h, p, r = simple_pose_of(crowd.camera)
    fov = hfov_from_focal(crowd.camera.K[0, 0], crowd.image_size[0])
    return {"hfov_deg": fov, "height_m": h, "pitch_deg": p, "roll_deg": r}


def test_thin_evidence_falls_back_or_its_intervals_hold_the_truth():
    inside, total = 0, 0
    for n_people, frames, seed, frozen in THIN:
        crowd = simulated_crowd(
            np.random.default_rng(seed), 6.0, 20.0, 2.0, 55.0, n_people=n_people, frames=frames
        )
        sample = crowd.frames
        if frozen:  # everyone stands where they were in the first frame
            sample = [(t, crowd.frames[0][1]) for t, _ in crowd.frames]
        res = self_calibrate(sample, crowd.image_size)
        if not res.ok:
            assert res.reason and "\n" not in res.reason
            continue
        for key, value in _truth(crowd).items():
            lo, hi = res.interval[key]
            half = (hi - lo) / 2
            # no single interval far off: the truth within two of its own half-widths
            assert abs(res.estimate[key] - value) <= 2 * half, (n_people, frames, key, res)
            inside += lo <= value <= hi
            total += 1
    # and together they hold the truth about as often as 68 % intervals should
    assert total == 0 or inside / total >= 0.5, (inside, total)
