"""Shapes, the causal mask, the inference API, and gradients in the joint (LT) stage."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mtvideo.errors import ResourceError
from mtvideo.model import Localization, build_model, load_model
from mtvideo.model.baselines import ConstantVelocity, KalmanPredictor, MonoLocoMLP
from mtvideo.model.batches import prepare
from mtvideo.model.localizer import Localizer, LocalizerConfig, attention_blocked, decode
from mtvideo.model.losses import localization_loss, trajectory_loss
from mtvideo.model.predictor import Predictor, PredictorConfig
from mtvideo.model.toy import make_toy_dataset

torch.set_num_threads(1)

SMALL_LOC = LocalizerConfig(d_model=32, n_heads=2, n_layers=2, dim_feedforward=64, head_hidden=64)
SMALL_PRED = PredictorConfig(d_model=16, n_heads=2, n_local_layers=1, n_global_layers=1,
                             dim_feedforward=32)  # fmt: skip


def test_shapes_default_architecture():
    loc, pred = Localizer(), Predictor()
    assert loc(torch.randn(3, 10, 34)).shape == (3, 10, 9)
    assert loc(torch.randn(3, 4, 34)).shape == (3, 4, 9)
    assert pred(torch.randn(3, 4, 2)).shape == (3, 6, 2)
    assert MonoLocoMLP().eval()(torch.randn(3, 10, 34)).shape == (3, 10, 9)
    for rule in (ConstantVelocity(), KalmanPredictor()):
        assert rule(torch.randn(3, 4, 2)).shape == (3, 6, 2)
    # released sizes: 34->256, 3 layers of 2 heads and ff 2048; predictor 6 + 4 layers of d 128
    sd = loc.state_dict()
    assert sd["embed.weight"].shape == (256, 34)
    assert sd["encoder.layers.2.linear1.weight"].shape == (2048, 256)
    assert sd["head.4.weight"].shape == (9, 1024)
    psd = pred.state_dict()
    assert psd["local_encoder.layers.5.linear1.weight"].shape == (512, 128)
    assert psd["global_encoder.layers.3.self_attn.in_proj_weight"].shape == (384, 128)
    with pytest.raises(ValueError, match=r"at most 10"):
        loc(torch.randn(1, 11, 34))


def test_attention_mask_table():
    valid = torch.tensor([[True, False, True]])
    blocked = attention_blocked(valid, causal=True)[0]
    expected = torch.tensor([[False, True, True], [False, False, True], [False, True, False]])
    assert torch.equal(blocked, expected)
    assert not attention_blocked(valid, causal=False)[0, 0, 2]


def test_causal_mask_hides_future_frames():
    torch.manual_seed(0)
    loc = Localizer(SMALL_LOC).eval()
    x = torch.randn(2, 10, 34)
    x2 = x.clone()
    x2[:, 6:] = torch.randn(2, 4, 34) * 5  # change the future only
    with torch.no_grad():
        a, b = loc(x), loc(x2)
    assert torch.allclose(a[:, :6], b[:, :6], atol=1e-5)
    assert not torch.allclose(a[:, 6:], b[:, 6:])
    # without the causal mask the past would change too (the mask is what hides the future)
    full = Localizer(LocalizerConfig(**{**SMALL_LOC.to_dict(), "causal": False}))
    full.load_state_dict(loc.state_dict())
    full.eval()
    with torch.no_grad():
        assert not torch.allclose(full(x)[:, :6], full(x2)[:, :6])


def test_missing_frames_are_hidden():
    torch.manual_seed(0)
    loc = Localizer(SMALL_LOC).eval()
    x = torch.randn(1, 5, 34)
    x2 = x.clone()
    x2[:, 1] = 100.0
    valid = torch.tensor([[True, False, True, True, True]])
    with torch.no_grad():
        a, b = loc(x, valid), loc(x2, valid)
    assert torch.allclose(a[:, [0, 2, 3, 4]], b[:, [0, 2, 3, 4]], atol=1e-5)


def test_localize_api_lengths_and_sliding_window():
    torch.manual_seed(0)
    mt = build_model(localizer_config=SMALL_LOC, predictor_config=SMALL_PRED).eval()
    data = make_toy_dataset(3, seed=5)
    loc = mt.localize(data.keypoints, data.K, lengths=np.array([10, 4, 1]))
    assert isinstance(loc, Localization)
    assert loc.xyz_cam.shape == (3, 10, 3) and loc.xyz_cam.dtype == np.float32
    assert loc.distance_m.shape == loc.sigma_m.shape == (3, 10)
    assert np.isfinite(loc.xyz_cam[0]).all() and np.isnan(loc.xyz_cam[1, 4:]).all()
    assert np.isfinite(loc.sigma_m[2, 0]) and np.isnan(loc.sigma_m[2, 1:]).all()
    assert (loc.sigma_m[0] > 0).all()
    np.testing.assert_allclose(
        np.linalg.norm(loc.xyz_cam[0], axis=-1), loc.distance_m[0], rtol=1e-4
    )
    # the same track, shorter: causal, so the first steps agree
    short = mt.localize(torch.as_tensor(data.keypoints[:1, :4]), data.K[0])
    np.testing.assert_allclose(short.xyz_cam[0], loc.xyz_cam[0, :4], atol=1e-4)
    # longer than the 10-step window: each later step sees the 10 steps ending at it
    long_kps = np.concatenate([data.keypoints[:1], data.keypoints[:1, :5]], axis=1)  # 15 steps
    out = mt.localize(long_kps, data.K[0])
    ref = mt.localize(long_kps[:, 5:15], data.K[0])
    np.testing.assert_allclose(out.xyz_cam[0, 14], ref.xyz_cam[0, 9], atol=1e-4)
    np.testing.assert_allclose(out.xyz_cam[0, :10], loc.xyz_cam[0], atol=1e-4)


def test_predict_api_is_translation_equivariant():
    torch.manual_seed(0)
    mt = build_model(localizer_config=SMALL_LOC, predictor_config=SMALL_PRED).eval()
    obs = np.cumsum(np.random.default_rng(0).normal(0, 0.5, (5, 4, 2)), axis=1).astype(np.float32)
    a = mt.predict(obs)
    b = mt.predict(obs + np.float32([100.0, -50.0]))
    assert a.shape == (5, 6, 2)
    np.testing.assert_allclose(b - a, np.broadcast_to([100.0, -50.0], a.shape), atol=1e-3)
    with pytest.raises(ValueError, match=r"\(B, 4, 2\)"):
        mt.predict(obs[:, :3])


def test_baseline_predictors_on_a_straight_line():
    obs = torch.tensor([[[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5]]])
    rel = obs - obs[:, -1:]
    expected = torch.stack([torch.arange(1, 7.0), 0.5 * torch.arange(1, 7.0)], -1)[None]
    assert torch.allclose(ConstantVelocity()(rel), expected, atol=1e-6)
    assert torch.allclose(KalmanPredictor()(rel), expected, atol=1e-3)


def test_gradients_reach_the_localizer_in_joint_training():
    torch.manual_seed(0)
    mt = build_model(localizer_config=SMALL_LOC, predictor_config=SMALL_PRED).train()
    p = prepare(make_toy_dataset(8, seed=3))
    x, det, tgt = p.batch(torch.arange(8))
    raw, world = mt.localize_world(x, det, tgt.R_world_from_cam, tgt.cam_center)
    pred = mt.predict_relative(world[:, :4, :2])
    loss_traj = trajectory_loss(pred, tgt.pos_world[:, 4:, :2], tgt.valid[:, 4:])
    loss_traj.backward(retain_graph=True)  # the prediction loss alone
    grads = [p.grad for p in mt.localizer.parameters()]
    assert all(g is not None for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    assert float(mt.localizer.embed.weight.grad.abs().sum()) > 0
    mt.zero_grad()
    loss_loc, _, _ = localization_loss(raw, tgt)
    (loss_loc + loss_traj).backward()
    assert float(mt.predictor.embed.weight.grad.abs().sum()) > 0


def test_decode_sigma_is_relative_scale_times_distance():
    raw = torch.zeros(1, 1, 9)
    raw[..., 2], raw[..., 3] = 20.0, np.log(0.1)
    d = decode(raw)
    assert float(d.sigma_m) == pytest.approx(2.0)
    assert d.box_size[0, 0].tolist() == pytest.approx([1.72, 0.75, 0.68])


def test_load_model_without_shipped_weights_is_a_clear_error(monkeypatch):
    import mtvideo.model.checkpoint as ck

    monkeypatch.setattr(ck, "default_weights_path", lambda: None)
    with pytest.raises(ResourceError, match=r"mtvideo train"):
        load_model(None)


@pytest.mark.parametrize("localizer", ["transformer", "monoloco"])
def test_bf16_inference_is_close_to_fp32(localizer):
    torch.manual_seed(0)
    cfg = SMALL_LOC if localizer == "transformer" else None
    mt = build_model(localizer, localizer_config=cfg, predictor_config=SMALL_PRED).eval()
    data = make_toy_dataset(4, seed=5)
    ref = mt.localize(data.keypoints[:, :4], data.K)
    obs = np.float32([[[500.0, 300.0], [500.5, 300.2], [501.0, 300.4], [501.5, 300.6]]])
    ref_pred = mt.predict(obs)
    mt.set_precision("bf16")
    assert mt.precision == "bf16"
    out = mt.localize(data.keypoints[:, :4], data.K)
    assert out.xyz_cam.dtype == np.float32
    np.testing.assert_allclose(out.xyz_cam, ref.xyz_cam, atol=0.05, rtol=0.05)
    # world coordinates far from the origin keep their precision (anchoring is float32)
    np.testing.assert_allclose(mt.predict(obs), ref_pred, atol=0.05)


def test_residual_predictor_starts_at_constant_velocity_and_learns():
    with pytest.raises(ValueError, match="residual"):
        PredictorConfig(residual="linear")
    cfg = PredictorConfig(**{**SMALL_PRED.to_dict(), "residual": "cv"})
    torch.manual_seed(0)
    pred = Predictor(cfg).eval()
    obs = torch.randn(5, 4, 2)
    obs = obs - obs[:, -1:]
    # a fresh residual predictor is exactly constant velocity (its output layer starts at zero)
    assert torch.allclose(pred(obs), ConstantVelocity()(obs), atol=1e-6)
    # ... and its corrections train: one step on a curving target moves it off the straight line
    pred.train()
    target = ConstantVelocity()(obs) + torch.tensor([0.0, 0.3])
    loss = trajectory_loss(pred(obs), target)
    loss.backward()
    assert pred.out.weight.grad.abs().sum() > 0
    # the plain (released) predictor is not tied to constant velocity
    assert not torch.allclose(Predictor(SMALL_PRED).eval()(obs), ConstantVelocity()(obs))


def test_inference_runs_in_eval_mode_and_restores_the_callers_modes():
    torch.manual_seed(0)
    mt = build_model(localizer_config=SMALL_LOC, predictor_config=SMALL_PRED)
    data = make_toy_dataset(4, seed=3)
    kps, K = data.keypoints[:, :4], data.K
    mt.eval()
    ref_loc = mt.localize(kps, K).distance_m
    ref_pred = mt.predict(np.cumsum(np.ones((4, 4, 2), np.float32), axis=1))
    mt.train()
    mt.localizer.encoder.layers[0].eval()  # a mixed state must come back exactly as it was
    before = {name: m.training for name, m in mt.named_modules()}
    # dropout is off inside the calls: the same numbers as in eval mode, twice
    for _ in range(2):
        np.testing.assert_array_equal(mt.localize(kps, K).distance_m, ref_loc)
        np.testing.assert_array_equal(
            mt.predict(np.cumsum(np.ones((4, 4, 2), np.float32), axis=1)), ref_pred
        )
    assert {name: m.training for name, m in mt.named_modules()} == before


def test_the_docs_state_the_shipped_architectures_parameter_counts():
    """docs/model.md names each part's exact parameter count (it once said 1.3 M for 2.0 M)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text(encoding="utf-8")
    mt = build_model()
    for part, module in (("localizer", mt.localizer), ("predictor", mt.predictor)):
        stated = re.search(rf"\(`{part}\.py`, ([\d,]+) parameters\)", text)
        assert stated, f"docs/model.md states no parameter count for {part}.py"
        assert int(stated.group(1).replace(",", "")) == sum(p.numel() for p in module.parameters())
