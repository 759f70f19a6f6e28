"""OpenPifpaf-style pose JSON: the real KITTI sample, JSON lines, round trips, malformed input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mtvideo.errors import InputError
from mtvideo.pose.jsonio import (
    PoseJsonlWriter,
    person_from_json,
    person_to_json,
    pifpaf_score,
    read_pifpaf_json,
    read_poses,
)
from mtvideo.pose.types import Person


def _person(x0: float = 100.0, y0: float = 50.0, conf: float = 0.8) -> Person:
    kps = np.zeros((17, 3), np.float32)
    kps[:, 0] = x0 + np.arange(17) * 2.0
    kps[:, 1] = y0 + np.arange(17) * 5.0
    kps[:, 2] = conf
    kps[3, 2] = 0.0  # one keypoint not found
    return Person(keypoints=kps, bbox=(x0 - 4, y0 - 4, x0 + 40, y0 + 92), score=0.731)


def test_kitti_sample_is_read_exactly(shared_data):
    path = shared_data / "kitti_pifpaf" / "002282.png.pifpaf.json"
    raw = json.loads(path.read_text())
    people = read_pifpaf_json(path)
    assert len(people) == len(raw) == 16
    for person, entry in zip(people, raw, strict=True):
        expected = np.asarray(entry["keypoints"], np.float32).reshape(17, 3)
        np.testing.assert_array_equal(person.keypoints, expected)
        # this older OpenPifpaf output stores corners x1, y1, x2, y2 (they match the keypoints)
        np.testing.assert_array_equal(person.bbox, np.asarray(entry["bbox"], np.float32))
        seen = expected[:, 2] > 0
        x1, y1, x2, y2 = person.bbox
        assert x1 - 1 <= expected[seen, 0].min() and expected[seen, 0].max() <= x2 + 1
        assert y1 - 1 <= expected[seen, 1].min() and expected[seen, 1].max() <= y2 + 1
        # no score in the file: OpenPifpaf's own formula
        assert person.score == pytest.approx(pifpaf_score(expected))
        assert 0.0 < person.score <= 1.0
    # the same file through the general reader: one frame
    frames = read_poses(path)
    assert len(frames) == 1 and frames[0].index == 0 and len(frames[0].people) == 16


def test_person_json_round_trip_uses_xywh():
    person = _person()
    data = person_to_json(person)
    assert len(data["keypoints"]) == 51
    assert data["bbox"] == [96.0, 46.0, 44.0, 96.0]  # x, y, w, h
    assert data["score"] == 0.731 and data["category_id"] == 1
    back = person_from_json(data)
    np.testing.assert_allclose(back.keypoints, person.keypoints, atol=1e-3)
    np.testing.assert_allclose(back.bbox, person.bbox, atol=1e-3)
    assert back.keypoints[3, 2] == 0.0  # a missing keypoint stays missing
    assert back.score == pytest.approx(0.731)


@pytest.mark.parametrize(
    ("bbox", "bbox_format", "expected"),
    [
        ([96.0, 46.0, 44.0, 96.0], "auto", [96.0, 46.0, 140.0, 142.0]),  # x, y, w, h
        ([96.0, 46.0, 140.0, 142.0], "auto", [96.0, 46.0, 140.0, 142.0]),  # corners
        ([96.0, 46.0, 44.0, 96.0], "xyxy", [96.0, 46.0, 44.0, 96.0]),
        ([96.0, 46.0, 140.0, 142.0], "xywh", [96.0, 46.0, 236.0, 188.0]),
    ],
)
def test_bbox_layouts(bbox, bbox_format, expected):
    data = person_to_json(_person())
    data["bbox"] = bbox
    np.testing.assert_allclose(person_from_json(data, bbox_format).bbox, expected)


def test_openpifpaf_video_lines_count_from_one(tmp_path):
    person = person_to_json(_person())
    path = tmp_path / "video.openpifpaf.json"
    lines = [
        {"frame": 1, "predictions": [person]},
        {"frame": 2, "predictions": []},
        {"frame": 4, "predictions": [person, person]},
    ]
    path.write_text("".join(json.dumps(x) + "\n" for x in lines) + "\n")
    frames = read_poses(path)
    assert [f.index for f in frames] == [0, 1, 3]
    assert [len(f.people) for f in frames] == [1, 0, 2]
    assert all(f.time_s is None for f in frames)
    assert [f.index for f in read_poses(path, frame_base=0)] == [1, 2, 4]


def test_bare_list_lines(tmp_path):
    person = person_to_json(_person())
    path = tmp_path / "lists.jsonl"
    path.write_text(json.dumps([person]) + "\n" + json.dumps([]) + "\n")
    frames = read_poses(path)
    assert [(f.index, len(f.people)) for f in frames] == [(0, 1), (1, 0)]


def test_writer_round_trip(tmp_path):
    path = tmp_path / "poses.jsonl"
    with PoseJsonlWriter(path) as sink:
        sink.write(0, 0.0, [_person()])
        sink.write(1, 1 / 7, [])
        sink.write(2, 2 / 7, [_person(300.0), _person(10.0)])
    assert (sink.frames, sink.people) == (3, 3)
    frames = read_poses(path)
    assert [f.index for f in frames] == [0, 1, 2]
    assert frames[1].time_s == pytest.approx(1 / 7, abs=1e-6)
    np.testing.assert_allclose(frames[2].people[0].keypoints, _person(300.0).keypoints, atol=1e-3)
    # written again from what was read: the same bytes
    again = tmp_path / "again.jsonl"
    with PoseJsonlWriter(again) as sink:
        for f in frames:
            sink.write(f.index, f.time_s, f.people)
    assert again.read_bytes() == path.read_bytes()


def test_writer_leaves_nothing_on_error(tmp_path):
    path = tmp_path / "poses.jsonl"
    with pytest.raises(RuntimeError), PoseJsonlWriter(path) as sink:
        sink.write(0, 0.0, [_person()])
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


_GOOD = json.dumps({"frame": 0, "time_s": 0.0, "predictions": []})


@pytest.mark.parametrize(
    ("bad_line", "message"),
    [
        ('{"frame": 1, "predictions": [', "malformed JSON"),
        ('{"frame": 1}', "'predictions'"),
        ('{"frame": 1, "time_s": 0.1, "predictions": [{"bbox": [0, 0, 1, 1]}]}', "keypoints"),
        ('{"frame": 1, "time_s": 0.1, "predictions": [{"keypoints": [1, 2, 3]}]}', "51 numbers"),
        ('{"frame": "x", "time_s": 0.1, "predictions": []}', "'frame' must be an integer"),
        ('{"frame": 0, "time_s": 0.1, "predictions": []}', "does not come after"),
        ('"just a string"', "expected a JSON list"),
    ],
)
def test_malformed_line_names_file_and_line(tmp_path, bad_line, message):
    path = tmp_path / "bad.jsonl"
    path.write_text(_GOOD + "\n\n" + bad_line + "\n")
    with pytest.raises(InputError) as err:
        read_poses(path)
    text = str(err.value)
    assert str(path) in text and "line 3" in text and message in text
    assert "\n" not in text


def test_bad_values_in_person(tmp_path):
    data = person_to_json(_person())
    data["keypoints"][4] = "x"
    path = tmp_path / "one.json"
    path.write_text(json.dumps([data]))
    with pytest.raises(InputError, match="person 0: 'keypoints' must hold only numbers"):
        read_pifpaf_json(path)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="poses file not found"):
        read_poses(tmp_path / "nope.jsonl")
    with pytest.raises(InputError, match="poses file not found"):
        read_pifpaf_json(tmp_path / "nope.json")
    binary = tmp_path / "binary.jsonl"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match=str(binary)):
        read_poses(binary)
