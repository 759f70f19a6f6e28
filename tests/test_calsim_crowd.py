"""The generalization test's crowds (mtvideo.synth.crowd): the issue's camera mix, real ETH/UCY
walkers passing through the view, the lens, and level cameras that fall back."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.calibration import self_calibrate
from mtvideo.synth.crowd import VISIBLE_S, CrowdCamera, draw_cameras, real_crowd, track_pool


@pytest.fixture(scope="module")
def eth_ucy(shared_data):
    return str(shared_data / "eth_ucy")


def test_camera_mix_covers_the_issue_ranges():
    cams = draw_cameras(np.random.default_rng(3), 300, (5, 40), False, 0.5, level=30)
    tilted, level = cams[:300], cams[300:]
    for attr, lo, hi in (("hfov_deg", 30, 90), ("height_m", 3, 15), ("pitch_deg", 5, 45)):
        v = np.array([getattr(c, attr) for c in tilted])
        assert lo <= v.min() < lo + 3 and hi - 3 < v.max() <= hi, attr
    assert max(abs(c.roll_deg) for c in cams) <= 5.0
    assert all(-1.0 <= c.pitch_deg <= 2.0 for c in level)
    people = np.array([c.n_people for c in tilted])
    assert people.min() == 5 and people.max() == 40
    lens = np.array([c.k1 for c in tilted])
    assert 0.4 < np.mean(lens < 0) < 0.6 and lens.min() >= -0.3


def test_people_pass_through_on_real_tracks(eth_ucy):
    """Each person is in view for one window of the clip at most (a pass, not the whole clip),
    and the walkers move at the speeds of the real tracks, slow and standing ones included."""
    cam = CrowdCamera(8.0, 20.0, 2.0, 60.0, 0.0, 15)
    crowd = real_crowd(np.random.default_rng(0), cam, eth_ucy)
    assert crowd is not None and len(crowd.statures) == 15
    seen = [len(people) for _, people in crowd.frames]
    assert max(seen) < 15 and sum(seen) > 15 * 5
    pool = track_pool(eth_ucy, VISIBLE_S - 0.5)
    xy, _ = pool.sample(np.random.default_rng(1), 2000, 16, 0.5)
    speed = np.linalg.norm(np.diff(xy, axis=1), axis=-1).mean(1) / 0.5
    assert 0.1 < np.mean(speed < 0.3) < 0.6  # real crowds stand and linger
    assert 0.4 < np.median(speed) < 1.4  # univ, the most tracks, walks slowly (0.57 m/s)


def test_barrel_lens_pulls_points_towards_the_centre(eth_ucy):
    """The same crowd through a barrel lens sits nearer the image centre, more so at the edge."""
    base = CrowdCamera(6.0, 15.0, 0.0, 80.0, 0.0, 10)
    bent = CrowdCamera(6.0, 15.0, 0.0, 80.0, -0.25, 10)
    a = real_crowd(np.random.default_rng(5), base, eth_ucy)
    b = real_crowd(np.random.default_rng(5), bent, eth_ucy)
    centre = np.array([640.0, 360.0])

    def radii(crowd):
        kps = np.concatenate([p.keypoints for _, ps in crowd.frames for p in ps])
        return np.linalg.norm(kps[:, :2] - centre, axis=1), kps[:, 2] > 0

    ra, seen = radii(a)
    rb, _ = radii(b)
    ok = seen & (ra > 50)
    assert np.all(rb[ok] < ra[ok])
    shrink = 1 - rb[ok] / ra[ok]
    far = ra[ok] > np.percentile(ra[ok], 75)
    assert shrink[far].mean() > 2 * shrink[~far].mean()


def test_level_camera_falls_back_with_one_line(eth_ucy):
    cam = CrowdCamera(5.0, 0.5, 1.0, 60.0, 0.0, 20)
    crowd = real_crowd(np.random.default_rng(2), cam, eth_ucy)
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
    assert not res.ok
    assert res.reason and "\n" not in res.reason
