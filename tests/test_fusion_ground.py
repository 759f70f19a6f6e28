"""Geometric ground localization (:func:`ground_position`) and its fusion with the network."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mtvideo.camera import Camera
from mtvideo.pipeline import fusion
from mtvideo.pipeline.fusion import ANKLE_HEIGHT_M, fuse_ground, ground_position

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def camera() -> Camera:
    return Camera.from_file(REPO / "examples" / "campus_walk.camera.json")


def _person(camera: Camera, xy: np.ndarray, height_m: float = 1.75):
    """Undistorted keypoints with the ankles 0.1 m above ``xy`` and the head at ``height_m``, and
    the distorted-pixel box from the feet (Z = 0) to the head."""
    n = len(xy)
    kps = np.zeros((n, 17, 3))
    ankle = np.c_[xy, np.full(n, ANKLE_HEIGHT_M)]
    uv_ankle, _ = camera.project(ankle, distort=False)
    uv_head, _ = camera.project(np.c_[xy, np.full(n, height_m)], distort=False)
    for j in fusion.ANKLES:
        kps[:, j, :2] = uv_ankle
        kps[:, j, 2] = 0.9
    kps[:, 0, :2] = uv_head
    kps[:, 0, 2] = 0.9
    foot, _ = camera.project(np.c_[xy, np.zeros(n)], distort=True)
    head, _ = camera.project(np.c_[xy, np.full(n, height_m)], distort=True)
    boxes = np.c_[foot[:, 0] - 10, head[:, 1], foot[:, 0] + 10, foot[:, 1]]
    return kps, boxes


def test_ground_position_recovers_the_true_ground_point(camera):
    xy = np.array([[-4.2, -7.4], [-11.3, -5.6], [-9.0, -12.6], [2.0, 1.0]])
    kps, boxes = _person(camera, xy)
    got, sigma, usable = ground_position(camera, kps, boxes)
    assert usable.all()
    np.testing.assert_allclose(got, xy, atol=0.02)
    # the ankles intersected with Z = 0 (the old rule) land metres away at this grazing angle
    far = camera.ground_point(camera.project(np.c_[xy, np.full(4, ANKLE_HEIGHT_M)])[0])[0]
    assert np.linalg.norm(far - xy, axis=1).min() > 0.15
    assert np.isfinite(sigma).all() and (sigma > 0).all()


def test_sigma_grows_with_distance(camera):
    foot = camera.center_world[:2]
    fwd = camera.R_world_from_cam[:2, 2] / np.linalg.norm(camera.R_world_from_cam[:2, 2])
    xy = foot + np.outer([15.0, 25.0, 35.0], fwd)
    kps, boxes = _person(camera, xy)
    _, sigma, usable = ground_position(camera, kps, boxes)
    assert usable.all()
    assert sigma[0] < sigma[1] < sigma[2]
    # a less certain camera tilt widens it
    _, wider, _ = ground_position(camera, kps, boxes, pose_std_deg=1.0)
    assert (wider > sigma).all()
    # and so does a less certain camera height, by its share of each ground distance
    _, taller, _ = ground_position(camera, kps, boxes, height_rel_std=0.08)
    std, taller_std = sigma / fusion.LAPLACE_B_PER_STD, taller / fusion.LAPLACE_B_PER_STD
    d = np.linalg.norm(xy - foot, axis=1)
    np.testing.assert_allclose(np.square(taller_std) - np.square(std), np.square(0.08 * d),
                               rtol=0.02)  # fmt: skip


def test_unusable_without_visible_feet(camera):
    xy = np.array([[-4.2, -7.4], [-11.3, -5.6], [-9.0, -12.6]])
    kps, boxes = _person(camera, xy)
    kps[0, fusion.ANKLES, 2] = 0.1  # ankles not confidently seen
    boxes[1, 3] = camera.image_size[1] - 0.5  # box cut by the lower image edge
    got, sigma, usable = ground_position(camera, kps, boxes)
    assert usable.tolist() == [False, False, True]
    assert np.isnan(got[:2]).all() and np.isnan(sigma[:2]).all()
    assert ground_position(camera, np.zeros((0, 17, 3)), np.zeros((0, 4)))[2].shape == (0,)


def test_fuse_ground_weights_by_uncertainty():
    geo = np.array([[0.0, 0.0], [0.0, 0.0], [np.nan, np.nan]])
    net = np.array([[3.0, 0.0], [3.0, 0.0], [5.0, 5.0]])
    xy, b = fuse_ground(geo, np.array([0.1, 1.0, np.nan]), np.array([True, True, False]),
                        net, np.array([1.0, 1.0, 2.0]), b_net_scale=1.0)  # fmt: skip
    # b 0.1 vs 1.0: weights 100 : 1
    assert xy[0, 0] == pytest.approx(3.0 / 101.0)
    assert xy[1, 0] == pytest.approx(1.5)
    assert b[1] == pytest.approx(math.sqrt(0.5))
    assert b[0] < 0.1
    np.testing.assert_array_equal(xy[2], [5.0, 5.0])  # no feet: the network's as is
    assert b[2] == 2.0


def test_fuse_ground_widens_the_network_by_the_focal_uncertainty():
    """A self-calibrated focal length known to 15 % makes the network's distances 15 % uncertain:
    its b grows by that share of the ground distance from the camera's foot point, in quadrature,
    and the fusion leans towards the feet."""
    geo = np.array([[0.0, 20.0], [0.0, 5.0]])
    net = np.array([[0.0, 22.0], [0.0, 5.5]])
    args = (geo, np.array([1.0, 1.0]), np.array([True, True]), net, np.array([1.0, 1.0]))
    plain_xy, plain_b = fuse_ground(*args, b_net_scale=1.0)
    xy, b = fuse_ground(*args, b_net_scale=1.0, net_rel_std=0.15, origin_xy=np.zeros(2))
    b_net = np.hypot(1.0, fusion.LAPLACE_B_PER_STD * 0.15 * np.array([22.0, 5.5]))
    w_net = 1.0 / (1.0 + np.square(b_net))  # the feet's b is 1
    np.testing.assert_allclose(xy[:, 1], geo[:, 1] + w_net * (net[:, 1] - geo[:, 1]))
    assert (xy[:, 1] < plain_xy[:, 1]).all() and (b > plain_b).all()
    # without an origin, or at 0, nothing changes
    same_xy, same_b = fuse_ground(*args, b_net_scale=1.0, net_rel_std=0.0, origin_xy=np.zeros(2))
    np.testing.assert_array_equal(same_xy, plain_xy)
    np.testing.assert_array_equal(same_b, plain_b)


def test_fuse_ground_feet_first_keeps_the_feet_where_seen():
    """Under an estimated camera the feet place everyone whose feet are seen (their b kept), the
    network the rest."""
    geo = np.array([[0.0, 20.0], [np.nan, np.nan]])
    net = np.array([[0.0, 22.0], [1.0, 30.0]])
    args = (geo, np.array([1.0, np.nan]), np.array([True, False]), net, np.array([0.5, 2.0]))
    xy, b = fuse_ground(*args, b_net_scale=1.0, feet_first=True)
    np.testing.assert_array_equal(xy, [[0.0, 20.0], [1.0, 30.0]])
    np.testing.assert_array_equal(b, [1.0, 2.0])
    fused, _ = fuse_ground(*args, b_net_scale=1.0)
    assert 20.0 < fused[0, 1] < 22.0  # the network's b of 0.5 would have pulled it


def test_kitti_ankle_path_uncertainty_is_honest(shared_data):
    """On real OpenPifpaf keypoints with KITTI's assumed level camera (tilt known to about 1°),
    half of the ground errors lie within b·ln 2 (docs/evaluation.md)."""
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        from ground import kitti
    finally:
        sys.path.pop(0)
    res = kitti(shared_data / "kitti_pifpaf" / "train.json", pose_std_deg=1.0)
    assert res["usable"] > 200
    assert 0.4 <= res["coverage"] <= 0.6
    assert res["bev_median_m"] < 2.0


def test_simulator_uncertainty_is_honest_at_every_distance():
    """The constants' source: on the simulator's detector model, half of the ankle estimates'
    errors lie within b·ln 2, near and far."""
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        from ground import synth
    finally:
        sys.path.pop(0)
    res = synth(sequences=600, seed=3)
    assert res["frames"] > 2000
    assert 0.46 <= res["coverage"] <= 0.58
    for name, b in res["bins"].items():
        assert 0.42 <= b["coverage"] <= 0.62, name


def test_dev_clip_snapshot_real_yolo_poses(example_clip, example_camera, shared_data):
    """Regression snapshot on the development clip (the ankles, the box and their mean were
    compared on it, docs/evaluation.md): real YOLO11n-pose people on 8 frames of the clip, placed
    by ground_position as ``process`` would feed it (undistorted keypoints, the YOLO keypoint
    rule, the tracker's boxes), against the clip's 3D ground truth; the ankles' midpoint on Z = 0
    (the old rule) is worse."""
    from mtvideo.evaluation.gt3d import read_gt3d
    from mtvideo.evaluation.matching import match_frames
    from mtvideo.pose.yolo_backend import YoloPoseEstimator
    from mtvideo.tracking.poses import detections_from_people
    from mtvideo.video import open_video

    camera = Camera.from_file(example_camera)
    gt = read_gt3d(shared_data / "clips" / "campus_walk.gt.txt")
    gt_boxes = gt.boxes.copy()
    gt_boxes[:, 2:] += gt_boxes[:, :2]
    yolo = YoloPoseEstimator(device="cpu")
    wanted = set(range(5, 150, 20))
    errs, old_errs, bs = [], [], []
    with open_video(example_clip) as reader:
        for frame in reader:
            if frame.index not in wanted:
                continue
            boxes, _, kps = detections_from_people(yolo(frame.image))
            und = kps.copy()
            und[..., :2] = camera.undistort_pixels(kps[..., :2])
            und[kps[..., 2] < 0.5] = 0.0  # YOLO's keypoint rule in process
            xy, b, ok = ground_position(camera, und, boxes)
            match = match_frames(np.full(len(boxes), frame.index + 1), boxes, gt.frames, gt_boxes)
            sel = ok & (match >= 0)
            truth = gt.xy[match[sel]]
            errs += list(np.linalg.norm(xy[sel] - truth, axis=1))
            bs += list(b[sel])
            ankles = kps[sel][:, fusion.ANKLES, :2].mean(axis=1)
            old, _ = camera.ground_point(ankles)
            old_errs += list(np.linalg.norm(old - truth, axis=1))
    errs, bs = np.asarray(errs), np.asarray(bs)
    assert len(errs) >= 35
    assert np.median(errs) <= 0.25 and np.percentile(errs, 90) <= 0.5
    assert np.median(old_errs) > np.median(errs) + 0.1
    assert 0.35 <= np.mean(errs <= np.log(2) * bs) <= 0.75


def test_network_b_scale_makes_kitti_ground_errors_honest(shared_data):
    """The shipped localizer's b times NET_B_SCALE holds half of its KITTI BEV errors (through
    the pipeline's 0.15 rule); b alone holds fewer. Fails when a retrained model needs a refit."""
    import torch

    from mtvideo.model import load_model
    from mtvideo.model.batches import prepare
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.evaluate import apply_keypoint_rule, localization_errors

    torch.set_num_threads(1)
    mt = load_model(None)
    data = apply_keypoint_rule(from_kitti_json(shared_data / "kitti_pifpaf" / "train.json"), 0.15)
    bev, *_, b, _ = localization_errors(mt, prepare(data, mt.localizer.config.zero_missing))
    _, fused_b = fuse_ground(np.full((len(b), 2), np.nan), np.full(len(b), np.nan),
                             np.zeros(len(b), bool), np.zeros((len(b), 2)), b)  # fmt: skip
    covered = np.mean(bev <= np.log(2) * fused_b)
    assert 0.45 <= covered <= 0.55
    assert np.mean(bev <= np.log(2) * b) < covered - 0.03
