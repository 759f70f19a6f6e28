"""Named COCO keypoints: one enum, the names the tables spell, and the pairs built from it."""

from __future__ import annotations

from mtvideo.pose.types import COCO_KEYPOINTS, N_KEYPOINTS, Keypoint


def test_keypoint_names_follow_the_coco_order():
    # COCO's published order (person_keypoints): the layout every pose file and table uses
    coco = [
        "nose",
        "left_eye",
        "right_eye",
        "left_ear",
        "right_ear",
        "left_shoulder",
        "right_shoulder",
        "left_elbow",
        "right_elbow",
        "left_wrist",
        "right_wrist",
        "left_hip",
        "right_hip",
        "left_knee",
        "right_knee",
        "left_ankle",
        "right_ankle",
    ]
    assert tuple(coco) == COCO_KEYPOINTS and N_KEYPOINTS == 17
    assert all(COCO_KEYPOINTS[k] == k.name.lower() for k in Keypoint)


def test_left_right_pairs_and_the_feet_use_the_names():
    from mtvideo.pipeline import fusion
    from mtvideo.synth.skeleton import FLIP_INDEX, LR_PAIRS

    assert [COCO_KEYPOINTS[i] for i in fusion.ANKLES] == ["left_ankle", "right_ankle"]
    for left, right in LR_PAIRS:
        assert COCO_KEYPOINTS[left].replace("left_", "right_") == COCO_KEYPOINTS[right]
    assert len(LR_PAIRS) == 8 and FLIP_INDEX[Keypoint.NOSE] == Keypoint.NOSE
