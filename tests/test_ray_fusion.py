"""The results table's ray-fusion row (``benchmarks/ray_fusion.py``): the feet's distance along a
known camera and its inverse-variance fusion with the network's."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mtvideo.camera import Camera, _rotation_level

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
try:
    from ray_fusion import fuse_distance, ground_distance_arrays
finally:
    sys.path.pop(0)


def test_ground_distance_recovers_a_standing_person():
    cam = Camera.default((1280, 720), hfov_deg=70, height_m=6.0)
    cam = Camera(
        K=cam.K, R_world_from_cam=_rotation_level(20.0), center_world=np.array([0, 0, 6.0])
    )
    feet = np.array([1.0, 18.0, 0.0])
    kps = np.zeros((1, 17, 3))
    for j, z in ((15, 0.05), (16, 0.05), (0, 1.65), (5, 1.4), (6, 1.4)):
        uv, _ = cam.project(feet + np.array([0, 0, z]))
        kps[0, j] = [*uv, 0.9]
    dist, sigma = ground_distance_arrays(
        cam.K[None], cam.R_world_from_cam[None], cam.center_world[None], kps, np.array([1.7])
    )
    truth = np.linalg.norm(feet + np.array([0, 0, 0.85]) - cam.center_world)
    # the ankles are 5 cm above the soles: the estimate is a little far, well within sigma
    assert dist[0] == pytest.approx(truth, abs=max(3 * sigma[0], 0.3))
    assert 0 < sigma[0] < 1.0


def test_fusion_weights_by_uncertainty():
    r, b = fuse_distance(np.array([20.0, 20.0, 20.0]), np.array([2.0, 0.01, 2.0]),
                         np.array([10.0, 10.0, np.nan]), np.array([0.1, 5.0, 0.1]))  # fmt: skip
    assert r[0] == pytest.approx(10.0, abs=0.05)  # the precise ground estimate wins
    assert r[1] == pytest.approx(20.0, abs=0.05)  # the precise network estimate wins
    assert r[2] == 20.0 and b[2] == 2.0  # no ground estimate: unchanged
    assert b[0] < 0.1
