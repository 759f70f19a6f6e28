"""Each loss against a hand-computed value; L_dir uses z, not z^2."""

from __future__ import annotations

import math

import pytest
import torch

from mtvideo.model.convert import R_LEVEL
from mtvideo.model.geometry import BOX_MEAN, cam_to_spherical
from mtvideo.model.losses import (
    LocTargets,
    directional_loss,
    l1_loss,
    laplace_loss,
    localization_loss,
    trajectory_loss,
)


def test_laplace_loss_hand_value():
    r_hat, s, r = torch.tensor([9.0, 12.0]), torch.tensor([0.0, 0.5]), torch.tensor([10.0, 10.0])
    # |1 - 0.9| e^0 + 0 = 0.1 ; |1 - 1.2| e^-0.5 + 0.5 = 0.621306
    expected = (0.1 + (0.2 * math.exp(-0.5) + 0.5)) / 2
    assert float(laplace_loss(r_hat, s, r)) == pytest.approx(expected, rel=1e-6)
    assert float(laplace_loss(r_hat, s, r, torch.tensor([True, False]))) == pytest.approx(0.1)


def test_l1_loss_hand_value():
    assert float(l1_loss(torch.tensor([1.0, -2.0, 0.5]), torch.tensor([0.0, 0.0, 0.0]))) == (
        pytest.approx(3.5 / 3)
    )


def test_directional_loss_hand_value():
    true = torch.tensor([[[0.0, 0], [1, 0], [2, 0]]])
    pred = torch.tensor([[[0.0, 0], [1, 0], [1, 1]]])  # cos 1, then cos 0
    assert float(directional_loss(pred, true, min_displacement=0.0)) == pytest.approx(0.5)


def test_directional_loss_ignores_standing_steps():
    true = torch.tensor([[[0.0, 0], [0.01, 0], [1.01, 0]]])  # first true step 1 cm: noise
    pred = torch.tensor([[[0.0, 0], [0, 1], [1, 1]]])
    assert float(directional_loss(pred, true, min_displacement=0.1)) == pytest.approx(0.0)
    assert float(directional_loss(pred, true, min_displacement=0.0)) == pytest.approx(0.5)
    standing = torch.zeros(1, 3, 2)
    p = pred.clone().requires_grad_(True)
    loss = directional_loss(p, standing)
    loss.backward()
    assert float(loss.detach()) == 0.0 and torch.isfinite(p.grad).all()


def test_directional_loss_respects_valid_mask():
    true = torch.tensor([[[0.0, 0], [1, 0], [2, 0]]])
    pred = torch.tensor([[[0.0, 0], [1, 0], [1, 1]]])
    valid = torch.tensor([[True, True, False]])
    assert float(directional_loss(pred, true, valid, 0.0)) == pytest.approx(0.0)


def test_trajectory_loss_hand_value():
    pred = torch.tensor([[[0.0, 0.0], [3.0, 4.0]]])
    assert float(trajectory_loss(pred, torch.zeros(1, 2, 2))) == pytest.approx(2.5)
    mask = torch.tensor([[True, False]])
    assert float(trajectory_loss(pred, torch.zeros(1, 2, 2), mask)) == pytest.approx(0.0)


def _targets(xyz_cam: torch.Tensor) -> LocTargets:
    T = xyz_cam.shape[1]
    R = torch.tensor(R_LEVEL, dtype=torch.float32).expand(1, T, 3, 3)
    C = torch.zeros(1, T, 3)
    theta, psi, r = cam_to_spherical(xyz_cam)
    return LocTargets(
        theta=theta,
        psi=psi,
        r=r,
        box_size=torch.tensor(BOX_MEAN).expand(1, T, 3),
        sin_cos=torch.tensor([0.0, 1.0]).expand(1, T, 2),
        pos_world=torch.einsum("btij,btj->bti", R, xyz_cam) + C,
        R_world_from_cam=R,
        cam_center=C,
        valid=torch.ones(1, T, dtype=torch.bool),
    )


def test_localization_loss_composition_hand_value():
    xyz = torch.tensor([[[0.0, 0.5, 4.0], [1.0, 0.5, 5.0]]])
    tgt = _targets(xyz)
    raw = torch.zeros(1, 2, 9)
    raw[..., 0] = tgt.theta + 0.1
    raw[..., 1] = tgt.psi - 0.2
    raw[..., 2] = tgt.r * 1.1  # relative error 0.1, s = 0
    raw[..., 4:7] = torch.tensor([0.5, -0.5, 1.0])  # normalised box targets are 0
    raw[..., 7:9] = torch.tensor([0.6, 0.8])  # vs (0, 1): mean(0.6, 0.2) = 0.4
    total, terms, _ = localization_loss(raw, tgt, lambda_dir=0.0)
    assert float(terms["laplace"]) == pytest.approx(0.1, rel=1e-5)
    assert float(terms["theta"]) == pytest.approx(0.1, rel=1e-5)
    assert float(terms["psi"]) == pytest.approx(0.2, rel=1e-5)
    assert float(terms["ori"]) == pytest.approx(0.4, rel=1e-5)
    assert float(total) == pytest.approx(0.1 + 0.1 + 0.2 + 0.5 + 0.5 + 1.0 + 0.4, rel=1e-5)
    total_dir, terms_dir, _ = localization_loss(raw, tgt, lambda_dir=0.05, min_displacement=0.0)
    assert float(total_dir) == pytest.approx(float(total) + 0.05 * float(terms_dir["dir"]))


def test_directional_term_uses_z_not_z_squared():
    # walking diagonally in the camera's x-z plane; world XY of a level camera is (x, z)
    xyz = torch.tensor([[[0.0, 0.5, 2.0], [1.0, 0.5, 3.0], [2.0, 0.5, 3.5]]])
    tgt = _targets(xyz)
    raw = torch.zeros(1, 3, 9)
    raw[..., 0], raw[..., 1], raw[..., 2] = tgt.theta, tgt.psi, tgt.r
    _, terms, world = localization_loss(raw, tgt, lambda_dir=0.05, min_displacement=0.0)
    assert float(terms["dir"]) == pytest.approx(0.0, abs=1e-6)  # exact estimate: no loss
    assert torch.allclose(world, tgt.pos_world, atol=1e-5)
    # the released code's z^2 would see another direction: (1, 5), (1, 3.25) vs (1, 1), (1, 0.5)
    xz2 = torch.stack([xyz[..., 0], xyz[..., 2] ** 2], -1)
    wrong = directional_loss(xz2, tgt.pos_world[..., :2], min_displacement=0.0)
    c1 = (1 + 5) / (math.sqrt(26) * math.sqrt(2))
    c2 = (1 + 3.25 * 0.5) / (math.sqrt(1 + 3.25**2) * math.sqrt(1.25))
    assert float(wrong) == pytest.approx(1 - (c1 + c2) / 2, rel=1e-5)
    assert float(wrong) > 0.05


def test_heading_errors_measure_the_step_direction():
    import numpy as np

    from mtvideo.model.evaluate import heading_errors

    t = torch.arange(5, dtype=torch.float32)
    truth = torch.stack([t, torch.zeros(5)], -1)[None]  # walking along +x, 1 m a step
    valid = torch.ones(1, 5, dtype=torch.bool)
    r = torch.full((1, 5), 12.0)
    turned = torch.stack([torch.zeros(5), t], -1)[None]  # same speed, along +y
    angle, r_step = heading_errors(turned, truth, valid, r)
    np.testing.assert_allclose(angle, 90.0, atol=1e-4)
    assert r_step.tolist() == [12.0] * 4
    backwards = truth.flip(1) + 3.0  # offset does not matter, direction does
    np.testing.assert_allclose(heading_errors(backwards, truth, valid, r)[0], 180.0, atol=1e-4)
    # a standing person's steps and a missed frame are not scored
    valid[0, 2] = False
    truth[0, 4] = truth[0, 3]
    angle, _ = heading_errors(truth + 0.5, truth, valid, r)
    assert len(angle) == 1 and abs(float(angle[0])) < 1e-4
