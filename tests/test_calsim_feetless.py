"""Where the feet are not seen, the network's distance is blended with a one-factor height prior
(mtvideo.pipeline.localize): scored on real OpenPifpaf keypoints (KITTI train.json) with the
knees and ankles cut off, as a crop by the frame or an obstacle leaves people."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mtvideo.pipeline.fusion import DEFAULT_FEET
from mtvideo.pipeline.localize import feet_seen, feetless_distance, height_prior_distance

LOWER_BODY = [13, 14, 15, 16]


@pytest.fixture(scope="module")
def kitti(shared_data):
    from mtvideo.model import load_model
    from mtvideo.model.batches import prepare
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.evaluate import apply_keypoint_rule, localize_prepared
    from mtvideo.pose.base import model_keypoint_threshold

    data = from_kitti_json(shared_data / "kitti_pifpaf" / "train.json")
    truth = np.asarray(data.pos_world)[:, 0] - np.asarray(data.cam_center)[:, 0]
    fy = np.asarray(data.K)[:, 1, 1]
    mt = load_model(None, backend="openpifpaf")
    out = {"r": np.linalg.norm(truth, axis=1), "fy": fy}
    for case in ("whole", "cut"):
        kps = np.array(data.keypoints, np.float32, copy=True)
        if case == "cut":
            kps[:, :, LOWER_BODY] = 0.0
        kept = apply_keypoint_rule(
            replace(data, keypoints=kps), model_keypoint_threshold("openpifpaf")
        )
        _, r_net = localize_prepared(mt, prepare(kept))
        kk = np.asarray(kept.keypoints)[:, 0].astype(np.float64)
        prior = np.array(
            [height_prior_distance(kk[i : i + 1], fy[i], DEFAULT_FEET.prior_factor)[0]
             for i in range(len(kk))]
        )  # fmt: skip
        out[case] = (kk, r_net[:, 0].numpy().astype(np.float64), prior)
    return out


def test_blend_beats_the_network_where_the_feet_are_cut(kitti):
    """The shipped localizer alone is 4.5 m off on average without the legs (it trained on
    these images, so that is even optimistic); the blend the pipeline uses is under 1.6 m."""
    kk, net, prior = kitti["cut"]
    seen = feet_seen(kk, np.zeros((len(kk), 4)), None, DEFAULT_FEET)
    assert not seen.any()
    r = feetless_distance(net, prior, seen, DEFAULT_FEET)
    ok = np.isfinite(prior)
    err_blend = np.abs(r[ok] - kitti["r"][ok]).mean()
    err_net = np.abs(net[ok] - kitti["r"][ok]).mean()
    assert err_blend < 1.6
    assert err_blend < 0.5 * err_net


def test_people_whose_feet_are_seen_keep_the_network(kitti):
    kk, net, prior = kitti["whole"]
    seen = feet_seen(kk, np.zeros((len(kk), 4)), None, DEFAULT_FEET)
    assert seen.mean() > 0.7
    r = feetless_distance(net, prior, seen, DEFAULT_FEET)
    np.testing.assert_array_equal(r[seen], net[seen])


def test_height_prior_reads_any_part_of_the_body(kitti):
    """The prior fits the keypoints' rows against their heights in the body, so cutting the
    legs off leaves its distance nearly where it was (a head-to-ankle extent would double)."""
    whole, cut = kitti["whole"][2], kitti["cut"][2]
    ok = np.isfinite(whole) & np.isfinite(cut)
    assert ok.mean() > 0.95
    ratio = np.median(cut[ok] / whole[ok])
    assert 0.93 < ratio < 1.07
    truth = kitti["r"][ok]
    assert np.median(np.abs(cut[ok] - truth) / truth) < 0.10


def test_height_prior_needs_a_span():
    """Two keypoints at one height (the hips) give no scale: NaN, not a guess."""
    kps = np.zeros((1, 17, 3))
    kps[0, [11, 12]] = [[100, 200, 0.9], [120, 201, 0.9]]
    assert np.isnan(height_prior_distance(kps, 700.0, 1.0)[0])
    kps[0, [5, 6]] = [[100, 150, 0.9], [120, 150, 0.9]]
    r = height_prior_distance(kps, 700.0, 1.0)[0]
    # 0.288 statures over 50 px: 173.6 px per stature, 700·1.7/173.6 m
    assert r == pytest.approx(700 * 1.7 / (50.5 / 0.288), rel=1e-3)
