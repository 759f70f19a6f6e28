"""The Kalman filter: official matrices, box/state conversions, ORU."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from mtvideo.tracking import kalman
from mtvideo.tracking.boxes import box_to_z, z_to_box
from mtvideo.tracking.kalman import BoxKalmanFilter, predict_state, update_state


def official_filterpy(box: np.ndarray) -> KalmanFilter:
    """The official setup, written against filterpy as the papers' code does."""
    kf = KalmanFilter(dim_x=7, dim_z=4)
    kf.F = np.array([[1, 0, 0, 0, 1, 0, 0], [0, 1, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0, 1],
                     [0, 0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 1, 0],
                     [0, 0, 0, 0, 0, 0, 1]], dtype=float)  # fmt: skip
    kf.H = np.eye(4, 7)
    kf.R[2:, 2:] *= 10.0
    kf.P[4:, 4:] *= 1000.0
    kf.P *= 10.0
    kf.Q[-1, -1] *= 0.01
    kf.Q[4:, 4:] *= 0.01
    kf.x[:4] = box_to_z(box).reshape(4, 1)
    return kf


def test_official_matrices():
    np.testing.assert_array_equal(np.diag(kalman.P0), [10, 10, 10, 10, 1e4, 1e4, 1e4])
    np.testing.assert_array_equal(np.diag(kalman.Q), [1, 1, 1, 1, 0.01, 0.01, 1e-4])
    np.testing.assert_array_equal(np.diag(kalman.R), [1, 1, 10, 10])
    assert np.count_nonzero(kalman.P0 - np.diag(np.diag(kalman.P0))) == 0
    expected_f = np.eye(7)
    expected_f[0, 4] = expected_f[1, 5] = expected_f[2, 6] = 1
    np.testing.assert_array_equal(kalman.F, expected_f)
    np.testing.assert_array_equal(kalman.H, np.eye(4, 7))


def test_predict_update_match_filterpy():
    box = np.array([100.0, 50.0, 140.0, 150.0])
    ours = BoxKalmanFilter(box)
    ref = official_filterpy(box)
    for k in range(1, 8):
        ours.predict()
        ref.predict()
        z = box_to_z(box + np.array([3.0, 1.0, 3.5, 1.2]) * k)
        ours.update(z)
        ref.update(z.reshape(4, 1))
        np.testing.assert_allclose(ours.x, ref.x.ravel(), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    "box", [[10, 20, 50, 120], [-30.5, -12.0, 15.25, 80.0], [600, 400, 640.5, 480.0]]
)
def test_box_state_round_trip(box):
    box = np.asarray(box, dtype=float)
    z = box_to_z(box)
    w, h = box[2] - box[0], box[3] - box[1]
    np.testing.assert_allclose(z[:3], [box[0] + w / 2, box[1] + h / 2, w * h])
    np.testing.assert_allclose(z_to_box(z), box, atol=1e-4)  # r carries h + 1e-6


def _observed_filter(boxes: list[np.ndarray]) -> BoxKalmanFilter:
    kf = BoxKalmanFilter(boxes[0])
    for b in boxes[1:]:
        kf.predict()
        kf.update(box_to_z(b))
    return kf


def test_oru_state_equals_replay_of_interpolated_boxes():
    step = np.array([4.0, 1.0, 4.0, 1.0])
    start = np.array([100.0, 100.0, 140.0, 200.0])
    kf = _observed_filter([start + k * step for k in range(4)])  # frames 0..3
    last_z = box_to_z(start + 3 * step)
    kf.predict()  # frame 4: first missed frame
    snapshot = (kf.x.copy(), kf.P.copy())
    kf.update(None)
    for _ in range(2):  # frames 5, 6 missed
        kf.predict()
        kf.update(None)
    kf.predict()  # frame 7: matched again, after a turn of the box size
    new_box = start + 7 * step + np.array([0.0, 0.0, 10.0, 20.0])
    z = box_to_z(new_box)
    kf.update(z)

    # expected: back to the first missed frame's prior, replay 4 interpolated boxes
    x, P = snapshot
    w1, h1 = np.sqrt(last_z[2] * last_z[3]), np.sqrt(last_z[2] / last_z[3])
    w2, h2 = np.sqrt(z[2] * z[3]), np.sqrt(z[2] / z[3])
    for i in range(1, 5):
        f = i / 4
        w, h = w1 + f * (w2 - w1), h1 + f * (h2 - h1)
        u, v = last_z[:2] + f * (z[:2] - last_z[:2])
        x, P = update_state(x, P, np.array([u, v, w * h, w / h]))
        if i < 4:
            x, P = predict_state(x, P)
    x, P = update_state(x, P, z)  # the official code applies the measurement once more
    np.testing.assert_allclose(kf.x, x, rtol=1e-12)
    np.testing.assert_allclose(kf.P, P, rtol=1e-12)


def test_oru_differs_from_plain_update():
    boxes = [np.array([0.0, 0.0, 40.0, 100.0]) + k * 5 for k in range(4)]
    kf = _observed_filter(boxes)
    plain = _observed_filter(boxes)
    for f in (kf, plain):
        for _ in range(3):
            f.predict()
            f.update(None)
        f.predict()
    z = box_to_z(boxes[-1] + np.array([30.0, -25.0, 30.0, -25.0]))  # a turn
    kf.update(z)
    x_plain, _ = update_state(plain.x, plain.P, z)
    assert not np.allclose(kf.x, x_plain, rtol=1e-3)


def test_short_oru_history_no_replay_and_no_crash():
    """Born, never matched again until after a gap: nothing to interpolate from."""
    kf = BoxKalmanFilter(np.array([0.0, 0.0, 10.0, 30.0]))
    for _ in range(3):
        kf.predict()
        kf.update(None)
    kf.predict()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kf.update(box_to_z(np.array([2.0, 0.0, 12.0, 30.0])))
    assert kf.observed and np.isfinite(kf.x).all()


def test_single_observation_then_gap_replays():
    kf = _observed_filter([np.array([0.0, 0.0, 10.0, 30.0]), np.array([1.0, 0.0, 11.0, 30.0])])
    kf.predict()
    kf.update(None)
    kf.predict()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # NumPy 2: no float() of arrays, no deprecations
        kf.update(box_to_z(np.array([3.0, 0.0, 13.0, 30.0])))
    assert np.isfinite(kf.x).all()


def test_warp_moves_state_and_snapshot_once():
    kf = _observed_filter([np.array([0.0, 0.0, 10.0, 30.0]), np.array([1.0, 0.0, 11.0, 30.0])])
    kf.predict()
    kf.update(None)
    before = kf.x.copy()
    frozen_before = kf._frozen.x.copy()
    kf.warp(np.eye(2), np.array([5.0, -3.0]))
    np.testing.assert_allclose(kf.x[:2], before[:2] + np.array([5.0, -3.0]))
    np.testing.assert_allclose(kf.x[2:], before[2:])
    np.testing.assert_allclose(kf._frozen.x[:2], frozen_before[:2] + np.array([5.0, -3.0]))
