"""The lean inference engine computes what the nn.Modules compute, and never goes stale."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mtvideo.model import build_model, load_model
from mtvideo.model.lean import engine_for
from mtvideo.model.localizer import LocalizerConfig
from mtvideo.model.predictor import PredictorConfig
from mtvideo.model.toy import make_toy_dataset

torch.set_num_threads(1)

DATA = make_toy_dataset(12, seed=5)
LENGTHS = np.array([4, 3, 2, 1] * 3)


def _outputs(mt, lean: bool) -> dict[str, np.ndarray]:
    mt.lean = lean
    full = mt.localize(DATA.keypoints, DATA.K)  # 10 steps
    part = mt.localize(DATA.keypoints[:, :4], DATA.K, LENGTHS)  # missing steps, causal mask
    obs = full.xyz_cam[:, :4][..., [0, 2]]
    return {
        "xyz_full": full.xyz_cam,
        "sigma_full": full.sigma_m,
        "box_full": full.box_size_m,
        "xyz_part": part.xyz_cam,
        "pred": mt.predict(obs),
    }


@pytest.fixture(scope="module")
def shipped():
    return load_model(None)


def _assert_close(a: dict, b: dict, atol: float) -> None:
    for key in a:
        np.testing.assert_array_equal(np.isnan(a[key]), np.isnan(b[key]), err_msg=key)
        np.testing.assert_allclose(a[key], b[key], atol=atol, rtol=0, err_msg=key)


def test_lean_equals_modules_in_float32_on_the_shipped_model(shipped):
    lean, modules = _outputs(shipped, True), _outputs(shipped, False)
    _assert_close(lean, modules, atol=1e-4)  # metres; float32 rounding of a different op order
    assert np.isnan(lean["xyz_part"][3, 1:]).all() and np.isfinite(lean["xyz_part"][0]).all()


@pytest.mark.parametrize("residual", ["none", "cv"])
@pytest.mark.parametrize("causal", [True, False])
def test_lean_equals_modules_for_other_configs(residual, causal):
    torch.manual_seed(1)
    mt = build_model(
        localizer_config=LocalizerConfig(seq_len=6, causal=causal, n_layers=2, d_model=64,
                                         dim_feedforward=128, head_hidden=64),
        predictor_config=PredictorConfig(residual=residual, n_local_layers=2, n_global_layers=1),
    ).eval()  # fmt: skip
    # seq_len 6 < 10 steps: the sliding windows of localize_raw go through the engine too
    _assert_close(_outputs(mt, True), _outputs(mt, False), atol=1e-4)


def test_lean_bfloat16_is_as_close_to_float32_as_the_modules_are(shipped):
    ref = _outputs(shipped, True)
    mt = load_model(None, precision="bf16")
    lean, modules = _outputs(mt, True), _outputs(mt, False)
    for key in ("xyz_full", "pred"):
        err_lean = np.nanmean(np.abs(lean[key] - ref[key]))
        err_modules = np.nanmean(np.abs(modules[key] - ref[key]))
        assert err_lean < 0.05, key  # metres, on people 4-40 m away
        assert err_lean < 2 * err_modules + 1e-3, key


def test_engine_follows_weight_changes():
    torch.manual_seed(2)
    mt = build_model().eval()
    before = _outputs(mt, True)
    with torch.no_grad():  # an in-place update, as an optimizer step makes
        mt.localizer.head[4].bias[2] += 1.0
        mt.predictor.local_encoder.layers[0].linear1.weight.mul_(1.5)
    after_lean, after_modules = _outputs(mt, True), _outputs(mt, False)
    _assert_close(after_lean, after_modules, atol=1e-4)
    assert np.nanmax(np.abs(after_lean["xyz_full"] - before["xyz_full"])) > 0.1
    # replaced weights (load_state_dict of another model) and a precision change
    other = build_model().eval()
    mt.load_state_dict(other.state_dict())
    _assert_close(_outputs(mt, True), _outputs(other, False), atol=1e-4)
    mt.set_precision("bf16")
    assert engine_for(mt.localizer).embed.dtype == torch.bfloat16


def test_gradients_and_baselines_use_the_modules():
    mt = build_model().train()
    assert mt._runner(mt.localizer) is mt.localizer  # training: dropout and autograd
    mt.eval()
    assert mt._runner(mt.localizer) is mt.localizer  # autograd is on
    with torch.no_grad():
        assert mt._runner(mt.localizer) is engine_for(mt.localizer)
    base = build_model("monoloco", "kalman")
    assert engine_for(base.localizer) is None and engine_for(base.predictor) is None
    x = torch.randn(2, 4, 2)
    assert torch.isfinite(base.eval().predict_relative(x)).all()
