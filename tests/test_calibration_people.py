"""Self-calibration on simulated crowds with known cameras (the detector noise model, 15 %
children), its fallbacks, and the camera file it writes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mtvideo.calibration import self_calibrate, simple_pose_of
from mtvideo.calibration.geometry import hfov_from_focal
from mtvideo.calibration.observations import KEYPOINT_RATIOS
from mtvideo.camera import Camera
from mtvideo.synth.simulated_crowd import simulated_crowd

#: Tolerances for a crowd of 30 and pitch 8–35° (about the 90th percentiles of the error table in
#: docs/calibration.md): relative FOV and height, pitch and roll in degrees.
TOL = {"hfov": 0.12, "height": 0.18, "pitch": 2.5, "roll": 1.5}


def _errors(result, camera, width):
    h, p, r = simple_pose_of(camera)
    e = result.estimate
    return {
        "hfov": e["hfov_deg"] / hfov_from_focal(camera.K[0, 0], width) - 1,
        "height": e["height_m"] / h - 1,
        "pitch": e["pitch_deg"] - p,
        "roll": e["roll_deg"] - r,
    }


@pytest.mark.parametrize(
    ("height", "pitch", "roll", "hfov", "seed"),
    [(7.0, 16.5, 3.0, 36.0, 1), (4.0, 25.0, -5.0, 70.0, 2), (10.0, 30.0, 0.0, 50.0, 3),
     (3.0, 12.0, 2.0, 60.0, 4)],
)  # fmt: skip
def test_simulated_cameras_within_tolerance(height, pitch, roll, hfov, seed):
    crowd = simulated_crowd(np.random.default_rng(seed), height, pitch, roll, hfov, n_people=30)
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
    assert res.ok, res.reason
    err = _errors(res, crowd.camera, crowd.image_size[0])
    for key, tol in TOL.items():
        assert abs(err[key]) <= tol, (key, err)
    assert abs(res.estimate["k1"]) < 0.1  # a pinhole is not read as a strong lens


#: Wide cameras with barrel lenses (surveillance), as (height, pitch, roll, hfov, k1, seed).
LENSES = [(9.5, 25.0, 0.0, 85.0, -0.25, 11), (8.0, 20.0, 2.0, 80.0, -0.25, 12),
          (6.0, 18.0, -5.0, 75.0, -0.2, 13), (5.0, 25.0, 0.0, 90.0, -0.3, 14)]  # fmt: skip


def test_barrel_lens_is_fitted(monkeypatch):
    """A barrel lens pulls the people near the edges inwards and shortens them, which a pinhole
    fit reads as a higher camera; the fitted lens finds k1 and cuts the mean height error
    by at least 30 %."""
    from mtvideo.calibration import people

    height_err = {True: [], False: []}
    for height, pitch, roll, hfov, k1, seed in LENSES:
        for fit_lens in (True, False):
            monkeypatch.setattr(people, "FIT_LENS", fit_lens)
            crowd = simulated_crowd(
                np.random.default_rng(seed), height, pitch, roll, hfov, n_people=30, k1=k1
            )
            res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
            assert res.ok, res.reason
            err = _errors(res, crowd.camera, crowd.image_size[0])
            height_err[fit_lens].append(abs(err["height"]))
            if fit_lens:
                for key, tol in TOL.items():
                    assert abs(err[key]) <= tol, (key, err)
                # about the 90th percentile of |k1 err| in docs/calibration.md (--lenses)
                assert res.estimate["k1"] == pytest.approx(k1, abs=0.15)
                assert res.camera().dist[0] == res.estimate["k1"]
    assert np.mean(height_err[True]) < 0.7 * np.mean(height_err[False]), height_err


def test_level_camera_reports_the_focal_unknown():
    crowd = simulated_crowd(np.random.default_rng(5), 1.6, 0.5, 0.0, 60.0, n_people=30)
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
    assert not res.ok
    assert "level" in res.reason
    assert res.describe()["focal_px"] is None and res.describe()["hfov_deg"] is None
    with pytest.raises(ValueError):
        res.camera()
    # the height is still measured (it does not need the focal length)
    assert res.estimate["height_m"] == pytest.approx(1.6, rel=0.15)


def test_two_people_fall_back():
    crowd = simulated_crowd(np.random.default_rng(6), 6.0, 20.0, 0.0, 50.0, n_people=2)
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=0)
    assert not res.ok
    assert res.reason.startswith("too few usable people")
    assert res.n_people <= 3


def test_people_who_never_move_count_once():
    crowd = simulated_crowd(np.random.default_rng(7), 6.0, 20.0, 0.0, 50.0, n_people=30)
    frozen = [(t / 2.0, crowd.frames[10][1]) for t in range(40)]  # one frame seen for 20 s
    res = self_calibrate(frozen, crowd.image_size, bootstrap=0)
    assert not res.ok
    assert res.n_observations <= len(crowd.frames[10][1])
    assert res.n_static > 0


def test_camera_file_round_trips(tmp_path):
    crowd = simulated_crowd(np.random.default_rng(8), 6.0, 20.0, 2.0, 50.0, n_people=20)
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=8)
    assert res.ok, res.reason
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(res.to_json()))
    cam = Camera.from_file(path, crowd.image_size)
    mine = res.camera(crowd.image_size)
    np.testing.assert_allclose(cam.K, mine.K, rtol=1e-6)
    np.testing.assert_allclose(cam.R_world_from_cam, mine.R_world_from_cam, atol=1e-5)
    np.testing.assert_allclose(cam.center_world, mine.center_world, atol=1e-4)
    assert (cam.dist is None) == (mine.dist is None)
    if mine.dist is not None:  # the fitted lens travels with the file
        np.testing.assert_allclose(cam.dist, mine.dist, atol=1e-5)
        assert mine.dist[0] == pytest.approx(res.estimate["k1"], abs=1e-9)
    assert mine.pose_known and mine.source.startswith("self-calibrated")
    d = res.describe()
    json.dumps(d)  # JSON-able
    for key in ("hfov_deg", "focal_px", "height_m", "pitch_deg", "roll_deg", "k1"):
        assert d[f"{key}_std"] is not None and d[f"{key}_std"] > 0
        lo, hi = d[f"{key}_68"]
        assert lo <= hi
    assert d["n_people"] >= 15 and d["stature_prior_m"]["mean"] == 1.70
    assert "uncertainty" in res.to_json() and res.to_json()["source"] == mine.source


def test_keypoint_ratios_are_the_simulators():
    from mtvideo.synth.gait import joint_angles
    from mtvideo.synth.skeleton import keypoints_body_frame, make_bodies, sample_heights
    from mtvideo.synth.trajectories import synthetic_trajectories

    rng = np.random.default_rng(0)
    xy, _ = synthetic_trajectories(rng, 2000, 20, 0.5)
    speed = np.linalg.norm(np.gradient(xy, 0.5, axis=1), axis=-1)
    h = sample_heights(rng, 2000, child_fraction=0.0)
    bodies = make_bodies(h, rng)
    kp = keypoints_body_frame(bodies, joint_angles(rng, bodies, speed, 0.5))
    z = (kp[..., 2] / h[:, None, None]).mean(axis=(0, 1))
    for k, ratio in KEYPOINT_RATIOS.items():
        assert ratio == pytest.approx(z[k], abs=0.004), k
    assert math.isclose(KEYPOINT_RATIOS[1], KEYPOINT_RATIOS[2])


def _standing_crowd(rng, n=20, frames=8, f=1200.0, h=7.0, pitch=16.5, roll=3.0):
    """People standing 15–35 m away, each facing a random way: their head, shoulders and ankles
    sit off the body axis by the standing offsets (``PART_OFFSETS``' ``a``) along that way, as
    the simulator's bodies do. Observations and the true parameter vector of the refinement."""
    from mtvideo.calibration.geometry import rotations
    from mtvideo.calibration.observations import PARTS, SPAN_RATIO, Observations
    from mtvideo.calibration.people import PART_OFFSETS

    size = (768, 576)
    R = rotations(math.radians(pitch), math.radians(roll))
    ratio = np.array([0.915, 0.81, 0.522, 0.0565])
    forward = np.array([a for a, _ in PART_OFFSETS])
    X, Y, H = rng.uniform(-7, 7, n), rng.uniform(15, 35, n), rng.uniform(1.6, 1.8, n)
    way = rng.uniform(-math.pi, math.pi, n)
    uv = []
    for _ in range(frames):
        for i in range(n):
            P = np.c_[np.full(4, X[i]), np.full(4, Y[i]), ratio * H[i] - h]
            P[:, :2] += forward[:, None] * [math.cos(way[i]), math.sin(way[i])] * H[i]
            cam = P @ R
            pix = f * cam[:, :2] / cam[:, 2:] + np.array(size) / 2
            uv.append(pix + rng.normal(0, 0.3, (4, 2)))
    uv = np.array(uv)
    size_px = np.linalg.norm(uv[:, 3] - uv[:, 0], axis=1)
    sigma = np.array([p[2] for p in PARTS])[None] * (size_px / SPAN_RATIO)[:, None] + 1.0
    obs = Observations(
        uv=uv,
        sigma=sigma,
        ratio=np.tile(ratio, (len(uv), 1)),
        mask=np.ones((len(uv), 4), bool),
        frame=np.repeat(np.arange(frames), n),
        time_s=np.repeat(np.arange(frames, dtype=float), n),
        track=np.tile(np.arange(n), frames),
        size_px=size_px,
    )
    truth = [math.log(f), math.radians(pitch), math.radians(roll), math.log(h)]
    x0 = np.r_[truth, np.tile(X, frames), np.tile(Y, frames), np.log(H)]
    return obs, x0, size


def test_each_standing_person_faces_a_way_of_their_own():
    """A person who stands still repeats one head offset in every frame; unmodelled, a few such
    people turn the verticals. The per-person facing of the refinement absorbs it."""
    from mtvideo.calibration.people import refine

    err = {False: [], True: []}
    for seed in range(4):
        obs, x0, size = _standing_crowd(np.random.default_rng(seed))
        still = (np.zeros((len(obs), 2)), np.zeros(len(obs)))
        for facing in (False, True):
            fit = refine(obs, size, x0, 1.70, 0.09, still, facing=facing)
            err[facing].append(abs(fit.focal_px / 1200.0 - 1))
    assert max(err[True]) < 0.06, err
    assert np.mean(err[True]) < 0.6 * np.mean(err[False]), err
