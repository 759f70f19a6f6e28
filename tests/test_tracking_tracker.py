"""Tracker behaviour: identities, birth latency, gaps, empty frames, borders, pitfalls."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from mtvideo.pose.types import Person
from mtvideo.tracking import DeepOCSort, TrackerConfig, Tracks, detections_from_people
from mtvideo.tracking.poses import boxes_from_keypoints
from mtvideo.tracking.track import Track

OFF = TrackerConfig(appearance=False, cmc=False, adaptive_weighting=False)


def walk(start, step, n):
    start, step = np.asarray(start, float), np.asarray(step, float)
    return [start + k * step for k in range(n)]


def run(frames, config=OFF, scores=0.9):
    """frames: list of lists of boxes. Returns per-frame {id: box}."""
    trk = DeepOCSort(config, fps=25.0)
    out = []
    for boxes in frames:
        b = np.asarray(boxes, float).reshape(-1, 4)
        tracks = trk.update(b, np.full(len(b), scores))
        out.append(dict(zip(tracks.ids.tolist(), tracks.boxes, strict=True)))
    return out


def test_linear_motion_one_id():
    frames = [[b] for b in walk([10, 20, 50, 120], [6, 1, 6, 1], 40)]
    ids = {i for f in run(frames) for i in f}
    assert ids == {1}


def test_two_people_keep_ids():
    a = walk([10, 20, 50, 120], [5, 0, 5, 0], 30)
    b = walk([400, 20, 440, 120], [-5, 0, -5, 0], 30)
    out = run([[x, y] for x, y in zip(a, b, strict=True)])
    assert all(len(f) == 2 for f in out)
    left = {min(f, key=lambda i: f[i][0]) for f in out}
    right = {max(f, key=lambda i: f[i][0]) for f in out}
    assert len(left) == len(right) == 1 and left != right


@pytest.mark.parametrize("birth", [5, 12])
def test_birth_latency(birth):
    frames = [[] for _ in range(birth)] + [[b] for b in walk([0, 0, 40, 100], [2, 0, 2, 0], 10)]
    out = run(frames)
    first = next(i for i, f in enumerate(out) if f)
    assert first == birth + 3  # born at f, matched at f+1, f+2, f+3 → output from f+3


def test_first_frames_output_immediately():
    out = run([[b] for b in walk([0, 0, 40, 100], [2, 0, 2, 0], 4)])
    assert all(len(f) == 1 for f in out)  # frame_count ≤ min_hits: everything matched is output


@pytest.mark.parametrize(("gap", "same_id"), [(5, True), (30, True), (31, False)])
def test_gap_and_max_age(gap, same_id):
    boxes = walk([100, 100, 140, 200], [1, 0, 1, 0], 10 + gap + 10)
    frames = [[b] for b in boxes[:10]] + [[] for _ in range(gap)] + [[b] for b in boxes[10 + gap :]]
    out = run(frames)
    ids = sorted({i for f in out for i in f})
    assert (ids == [1]) == same_id


def _stops_behind_an_occluder() -> list[list[np.ndarray]]:
    """Walks at 6 px a frame, hidden 6 frames, found where it was last seen (it stopped): the
    prediction has run 36 px ahead of a 40 px wide box, so only OCR's last observation matches."""
    moving = walk([100, 100, 140, 200], [6, 0, 6, 0], 12)
    return [[b] for b in moving] + [[]] * 6 + [[moving[-1]]] * 5


def test_ocr_switch_recovers_a_stopped_person():
    with_ocr = run(_stops_behind_an_occluder())
    without = run(_stops_behind_an_occluder(), dataclasses.replace(OFF, ocr=False))
    assert {i for f in with_ocr for i in f} == {1}
    assert {i for f in without for i in f} == {1, 2}  # a new identity after the gap


@pytest.mark.parametrize("gap", [3, 12])
def test_oru_switch_replays_the_gap(gap):
    moving = walk([100, 100, 140, 200], [6, 0, 6, 0], 12)
    frames = [[b] for b in moving] + [[]] * gap + [[moving[-1]]]
    states = {}
    for oru in (True, False):
        trk = DeepOCSort(dataclasses.replace(OFF, oru=oru))
        for boxes in frames:
            b = np.asarray(boxes, float).reshape(-1, 4)
            trk.update(b, np.full(len(b), 0.9))
        assert len(trk.tracks) == 1 and trk.tracks[0].time_since_update == 0
        states[oru] = trk.tracks[0].kf.x.copy()
    # the replay of the (motionless) gap slows the track down; a plain update keeps more speed
    assert 0 < states[True][4] < states[False][4]
    assert states[True][0] < states[False][0]


def test_max_age_seconds():
    cfg = TrackerConfig(max_age_s=2.0)
    assert DeepOCSort(cfg, fps=7.0).max_age == 14
    assert DeepOCSort(cfg, fps=29.97).max_age == 60
    assert DeepOCSort(TrackerConfig(), fps=7.0).max_age == 30


def test_empty_frames_and_empty_arrays():
    trk = DeepOCSort(OFF)
    for boxes in (np.zeros((0, 4)), np.empty((0,)), []):
        out = trk.update(boxes, np.zeros(0))
        assert isinstance(out, Tracks) and len(out) == 0
        assert out.boxes.shape == (0, 4)


def test_low_scores_are_ignored():
    frames = [[b] for b in walk([0, 0, 40, 100], [2, 0, 2, 0], 10)]
    assert all(not f for f in run(frames, scores=0.6))  # strictly above det_thresh
    assert all(f for f in run(frames, scores=0.61))


def test_negative_coordinates_track_and_keep_velocity():
    # boxes at the top-left corner, whose coordinate sum is negative (the official
    # placeholder test `sum() >= 0` would treat them as "no observation")
    frames = [[b] for b in walk([-60, -90, 20, 10], [3, 2, 3, 2], 20)]
    out = run(frames)
    assert {i for f in out for i in f} == {1}
    np.testing.assert_allclose(out[-1][1], frames[-1][0])


def test_negative_box_gets_velocity():
    trk = Track(np.array([-60.0, -90.0, 20.0, 10.0]), 0, 0, delta_t=3)
    trk.predict()
    trk.update(np.array([-57.0, -88.0, 23.0, 12.0]), 0.9, 0)
    assert trk.velocity is None  # no observation before (the birth box is only the state)
    trk.predict()
    trk.update(np.array([-54.0, -86.0, 26.0, 14.0]), 0.9, 0)
    assert trk.velocity is not None and trk.velocity[1] > 0


def test_warp_moves_each_observation_once():
    trk = Track(np.array([0.0, 0.0, 10.0, 30.0]), 0, 0, delta_t=3)
    for k in range(1, 4):
        trk.predict()
        trk.update(np.array([k, 0.0, 10.0 + k, 30.0]), 0.9, 0)
    before = {a: b.copy() for a, b in trk.observations.items()}
    affine = np.array([[1.0, 0.0, 7.0], [0.0, 1.0, 0.0]])
    trk.warp(affine)
    for age, box in trk.observations.items():
        np.testing.assert_allclose(box, before[age] + [7, 0, 7, 0])
    np.testing.assert_allclose(trk.last_observation, before[3] + [7, 0, 7, 0])


def test_det_index_points_at_the_input_row():
    trk = DeepOCSort(OFF)
    a = walk([0, 0, 40, 100], [2, 0, 2, 0], 6)
    for box in a:
        boxes = np.array([[500, 500, 510, 510], box, [300, 0, 340, 100]], float)
        scores = np.array([0.1, 0.9, 0.2])
        out = trk.update(boxes, scores)
    assert out.det_index.tolist() == [1]
    np.testing.assert_allclose(out.boxes[0], a[-1])
    assert out.scores[0] == pytest.approx(0.9)


def test_no_numpy_warnings_through_oru_and_crossings():
    a = walk([0, 100, 40, 200], [6, 0, 6, 0], 40)
    b = walk([240, 100, 280, 200], [-6, 0, -6, 0], 40)
    frames = []
    for k in range(40):
        boxes = [a[k], b[k]] if not 15 <= k < 22 else [a[k]]
        frames.append(boxes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run(frames)


def test_bad_shapes_raise():
    trk = DeepOCSort(OFF)
    with pytest.raises(ValueError, match="boxes"):
        trk.update(np.zeros((2, 5)), np.zeros(2))
    with pytest.raises(ValueError, match="scores"):
        trk.update(np.zeros((2, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="keypoints"):
        trk.update(np.zeros((1, 4)), np.ones(1), keypoints=np.zeros((1, 5, 3)))


def test_config_validation():
    with pytest.raises(ValueError, match="det_thresh"):
        TrackerConfig(det_thresh=1.5)
    with pytest.raises(ValueError, match="delta_t"):
        TrackerConfig(delta_t=0)


def test_boxes_from_keypoints_rule():
    kps = np.zeros((17, 3))
    kps[:, 2] = 0.9
    kps[:, 0] = np.linspace(100, 120, 17)
    kps[:, 1] = np.linspace(50, 150, 17)  # 100 px from eyes to ankles
    box = boxes_from_keypoints(kps[None])[0]
    np.testing.assert_allclose(box, [100 - 6, 50 - 11, 120 + 6, 150 + 12])
    hidden = np.zeros((1, 17, 3))
    np.testing.assert_allclose(
        boxes_from_keypoints(hidden, fallback=np.array([[1, 2, 3, 4.0]])), [[1, 2, 3, 4]]
    )


def test_detections_from_people():
    kps = np.zeros((17, 3), np.float32)
    kps[:, 2] = 0.8
    kps[:, 0] = np.linspace(10, 30, 17)
    kps[:, 1] = np.linspace(10, 90, 17)
    people = [Person(kps, np.array([0, 0, 40, 100]), 0.7)]
    boxes, scores, keypoints = detections_from_people(people)
    assert boxes.shape == (1, 4) and scores.tolist() == pytest.approx([0.7])
    assert keypoints.shape == (1, 17, 3)
    empty = detections_from_people([])
    assert empty[0].shape == (0, 4) and empty[1].shape == (0,)
