"""The keypoint rule (``mtvideo.pose.rule``): one rule for ``process``, ``evaluate`` and the
training, with its floor of the most confident keypoints for faint people."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from mtvideo.model.batches import kept_by_rule, prepare
from mtvideo.model.evaluate import apply_keypoint_rule
from mtvideo.model.toy import make_toy_dataset
from mtvideo.pose.rule import MIN_KEPT, kept_keypoints


def test_the_threshold_rules_while_enough_keypoints_reach_it():
    conf = np.linspace(0.05, 0.95, 17)  # 14 at or over 0.2
    np.testing.assert_array_equal(kept_keypoints(conf, 0.2), conf >= 0.2)


def test_a_faint_person_keeps_its_most_confident_keypoints():
    conf = np.array([0.9, 0.12, 0.0, 0.1, 0.02, 0.11, 0.05, 0.08, 0.07, 0.13] + [0.0] * 7)
    kept = kept_keypoints(conf, 0.15)
    assert kept.sum() == MIN_KEPT == 7
    assert conf[kept].min() >= conf[~kept].max()
    # never a keypoint the detector did not give
    sparse = np.array([0.9, 0.3, 0.01] + [0.0] * 14)
    np.testing.assert_array_equal(kept_keypoints(sparse, 0.15), sparse > 0)
    assert kept_keypoints(np.full(17, np.nan), 0.15).sum() == 0
    # min_kept=0 is the bare threshold
    np.testing.assert_array_equal(kept_keypoints(conf, 0.15, min_kept=0), conf >= 0.15)


def test_training_evaluation_and_pipeline_share_the_rule():
    rng = np.random.default_rng(3)
    data = make_toy_dataset(8, seed=2)
    kps = data.keypoints.copy()
    present = kps[..., 2] > 0
    kps[..., 2] = np.where(present, rng.uniform(0.0, 0.4, present.shape) ** 2, 0.0)
    data = replace(data, keypoints=kps)
    expected = kept_keypoints(kps[..., 2], 0.15) & present
    assert (expected.sum(-1)[present.any(-1)] >= MIN_KEPT).all()  # the floor is exercised
    ruled = apply_keypoint_rule(data, 0.15)
    np.testing.assert_array_equal(ruled.keypoints[..., 2] > 0, expected)
    p = prepare(data)
    torch_kept = kept_by_rule(p.confidence, torch.full((8,), 0.15))
    np.testing.assert_array_equal(torch_kept.numpy(), expected & np.asarray(data.valid)[..., None])
    x = p.ruled(torch.arange(8), torch.full((8,), 0.15)).reshape(8, -1, 17, 2)
    assert ((x != 0).any(-1) <= torch.as_tensor(expected)).all()
