"""Checkpoints round-trip; the released state_dicts (official keys and shapes) load and agree
with a forward pass written the released way (sequence-first, in-place max_norm embeddings)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from mtvideo.errors import InputError
from mtvideo.model import build_model, import_official, load_checkpoint, save_checkpoint
from mtvideo.model.checkpoint import official_localizer, official_predictor
from mtvideo.model.localizer import LocalizerConfig
from mtvideo.model.predictor import PredictorConfig

torch.set_num_threads(1)


def _encoder(d, heads, layers, ff):  # the released layers: sequence first, post-LN, ReLU
    layer = nn.TransformerEncoderLayer(d_model=d, nhead=heads, dim_feedforward=ff, dropout=0.1)
    return nn.TransformerEncoder(layer, num_layers=layers, enable_nested_tensor=False)


def _emb(n, d):
    return nn.Embedding(n, d, max_norm=True)


class ReleasedLocalizer(nn.Module):
    """Module names and shapes of the released localization model."""

    def __init__(self):
        super().__init__()
        self.fc_in_traj, self.fc_out_traj = nn.Linear(34, 256), nn.Linear(256, 34)
        self.double_id_encoder = nn.Module()
        self.double_id_encoder.learned_encoding = _emb(10, 256)
        self.local_former = _encoder(256, 2, 3, 2048)
        self.regression_head = nn.Sequential(
            nn.Linear(256, 1024), nn.ReLU(), nn.Linear(1024, 1024), nn.ReLU(), nn.Linear(1024, 9)
        )

    def forward(self, x):  # (B, T, 34), bidirectional as released
        h = self.fc_in_traj(x) + self.double_id_encoder.learned_encoding(torch.arange(x.shape[1]))
        h = h.transpose(0, 1)
        out = (self.local_former(h) + h).transpose(0, 1)
        return self.regression_head(out)


class ReleasedPredictor(nn.Module):
    """Module names and shapes of the released trajectory model, unused modules included."""

    def __init__(self):
        super().__init__()
        d = 128
        self.fc_in_traj, self.fc_out_traj = nn.Linear(2, d), nn.Linear(d, 2)
        self.double_id_encoder = nn.Module()
        self.double_id_encoder.learned_encoding = _emb(10, d // 2)
        self.double_id_encoder.person_encoding = _emb(1000, d // 2)
        self.id_encoder = nn.Module()
        self.id_encoder.person_encoding = _emb(1000, d)
        unused = (("3dbb", "bb3d", 4, 9), ("2dbb", "bb2d", 4, 9), ("3dpose", "pose3d", 3, 198),
                  ("2dpose", "pose2d", 2, 198))  # fmt: skip
        for fc_name, enc_name, n_in, n in unused:
            setattr(self, f"fc_in_{fc_name}", nn.Linear(n_in, d))
            enc = nn.Module()
            enc.learned_encoding = _emb(n, d)
            setattr(self, f"{enc_name}_encoder", enc)
        self.local_former = _encoder(d, 4, 6, 512)
        self.global_former = _encoder(d, 4, 4, 512)

    def forward(self, obs_rel):  # (B, 4, 2) relative to the last observed step
        tokens = torch.cat([obs_rel, obs_rel[:, -1:].expand(-1, 6, 2)], 1)
        h = self.fc_in_traj(tokens)
        h = h.clone()
        h[..., 0::2] = h[..., 0::2] + self.double_id_encoder.learned_encoding(torch.arange(10))
        h[..., 1::2] = h[..., 1::2] + self.double_id_encoder.person_encoding(torch.zeros(10).long())
        h = h.transpose(0, 1)
        h = self.local_former(h) + h
        h = self.global_former(h) + h
        return self.fc_out_traj(h.transpose(0, 1))[:, 4:]


def _released_state_dicts():
    torch.manual_seed(0)
    loc, pred = ReleasedLocalizer(), ReleasedPredictor()
    return loc, pred, loc.state_dict(), pred.state_dict()


def test_released_key_set_is_the_expected_one():
    _, _, lsd, psd = _released_state_dicts()
    assert lsd["fc_in_traj.weight"].shape == (256, 34)
    assert lsd["double_id_encoder.learned_encoding.weight"].shape == (10, 256)
    assert lsd["local_former.layers.2.self_attn.in_proj_weight"].shape == (768, 256)
    assert lsd["regression_head.4.weight"].shape == (9, 1024)
    assert psd["double_id_encoder.person_encoding.weight"].shape == (1000, 64)
    assert {"bb3d_encoder.learned_encoding.weight", "pose2d_encoder.learned_encoding.weight",
            "id_encoder.person_encoding.weight", "fc_in_3dpose.weight"} <= set(psd)  # fmt: skip


def test_official_state_dicts_load_and_match_the_released_forward(tmp_path):
    ref_loc, ref_pred, lsd, psd = _released_state_dicts()
    torch.save(lsd, tmp_path / "best_loc_model.pth")
    torch.save({"model": psd, "epoch": 3}, tmp_path / "best_traj_model.pth")  # wrapped form
    mt = import_official(
        tmp_path / "best_loc_model.pth", tmp_path / "best_traj_model.pth", causal=False
    )
    assert mt.localizer.config == LocalizerConfig(causal=False, zero_missing=False)
    assert mt.predictor.config == PredictorConfig()
    ref_loc.eval()
    ref_pred.eval()
    x = torch.randn(3, 10, 34)
    obs = torch.cumsum(torch.randn(3, 4, 2), 1)
    obs = obs - obs[:, -1:]
    with torch.no_grad():
        assert torch.allclose(mt.localizer(x), ref_loc(x), atol=1e-4)
        assert torch.allclose(mt.predictor(obs), ref_pred(obs), atol=1e-4)
    # causal by default: the same weights, future frames hidden
    causal = official_localizer(lsd).eval()
    with torch.no_grad():
        assert torch.allclose(causal(x)[:, :1], ref_loc(x[:, :1]), atol=1e-4)
        assert torch.allclose(causal(x[:, :4]), causal(x)[:, :4], atol=1e-5)


def test_official_import_rejects_unknown_keys():
    _, _, lsd, _ = _released_state_dicts()
    lsd = dict(lsd, **{"something_else.weight": torch.zeros(1)})
    with pytest.raises(InputError, match=r"unexpected keys.*something_else"):
        official_localizer(lsd)
    with pytest.raises(InputError, match=r"missing key"):
        official_predictor({"fc_in_traj.weight": torch.zeros(128, 2)})


def test_checkpoint_round_trip(tmp_path):
    torch.manual_seed(1)
    cfg = LocalizerConfig(d_model=32, n_layers=1, dim_feedforward=64, head_hidden=32)
    mt = build_model(localizer_config=cfg, predictor="kalman").eval()
    history = [{"stage": "localizer", "data": {"path": "somewhere", "meta": {"seed": 3}}}]
    path = save_checkpoint(tmp_path / "m.pt", mt, history)
    back, info = load_checkpoint(path)
    assert info["history"] == history and info["localizer"]["config"]["d_model"] == 32
    assert back.predictor_kind == "kalman" and not back.training
    kps = np.random.default_rng(0).uniform(0, 500, (2, 5, 17, 3)).astype(np.float32)
    K = np.array([[500.0, 0, 250], [0, 500, 250], [0, 0, 1]], np.float32)
    np.testing.assert_allclose(
        back.localize(kps, K).xyz_cam, mt.localize(kps, K).xyz_cam, atol=1e-6
    )
    assert not list(tmp_path.glob(".*part*"))  # written atomically


def test_checkpoint_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match=r"no such checkpoint"):
        load_checkpoint(tmp_path / "nope.pt")
    torch.save({"a": torch.zeros(1)}, tmp_path / "plain.pt")
    with pytest.raises(InputError, match=r"plain.pt.*not an mtvideo checkpoint"):
        load_checkpoint(tmp_path / "plain.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(InputError, match=r"junk.pt: cannot read"):
        load_checkpoint(tmp_path / "junk.pt")


def test_evaluate_command_with_released_weights(tmp_path):
    from typer.testing import CliRunner

    from mtvideo.cli import app
    from mtvideo.model.data import write_dataset
    from mtvideo.model.toy import make_toy_dataset

    _, _, lsd, psd = _released_state_dicts()
    torch.save(lsd, tmp_path / "best_loc_model.pth")
    torch.save(psd, tmp_path / "best_traj_model.pth")
    write_dataset(tmp_path / "ds", {"test": make_toy_dataset(8, seed=1)})
    args = ["evaluate", "--data", str(tmp_path / "ds"), "--threads", "1",
            "--official-localizer", str(tmp_path / "best_loc_model.pth"),
            "--official-predictor", str(tmp_path / "best_traj_model.pth")]  # fmt: skip
    res = CliRunner().invoke(app, args, terminal_width=200)
    assert res.exit_code == 0, res.output
    assert "pred ADE" in res.output


@pytest.mark.parametrize(
    ("localizer", "predictor"), [("monoloco", "cv"), ("transformer", "kalman")]
)
def test_every_registered_kind_round_trips_through_a_checkpoint(tmp_path, localizer, predictor):
    """One table (mtvideo.model.kinds) builds the modules, names them and reads their configs
    back; the train CLI offers exactly its localizers."""
    from mtvideo.cli.model import LocalizerKind
    from mtvideo.model.kinds import LOCALIZERS, PREDICTORS

    assert {k.value for k in LocalizerKind} == set(LOCALIZERS)
    assert {"cv", "kalman"} <= set(PREDICTORS)
    model = build_model(localizer=localizer, predictor=predictor)
    assert (model.localizer_kind, model.predictor_kind) == (localizer, predictor)
    path = tmp_path / "m.pt"
    save_checkpoint(path, model)
    back, _ = load_checkpoint(path)
    assert (back.localizer_kind, back.predictor_kind) == (localizer, predictor)
    assert back.localizer.config == model.localizer.config
    assert back.predictor.config == model.predictor.config


def test_a_backend_gets_its_own_localizer_when_the_checkpoint_has_one(tmp_path):
    small = LocalizerConfig(d_model=32, n_layers=1, dim_feedforward=64, head_hidden=64)
    torch.manual_seed(0)
    default = build_model(localizer_config=small).eval()
    torch.manual_seed(1)
    other = build_model(localizer_config=small).eval()
    path = save_checkpoint(tmp_path / "mt.pt", default)
    payload = torch.load(path, weights_only=True)
    yolo = torch.load(save_checkpoint(tmp_path / "o.pt", other), weights_only=True)["localizer"]
    payload["backend_localizers"] = {"yolo": yolo}
    torch.save(payload, path)

    x = torch.randn(2, 10, 34)
    det = torch.ones(2, 10, dtype=torch.bool)
    with torch.no_grad():
        want_default = default.localizer(x, det)
        want_yolo = other.localizer(x, det)
    for backend, want, name in ((None, want_default, "default"),
                                ("openpifpaf", want_default, "default"),
                                ("yolo", want_yolo, "yolo")):  # fmt: skip
        model, info = load_checkpoint(path, backend=backend)
        with torch.no_grad():
            torch.testing.assert_close(model.localizer(x, det), want)
        assert model.metadata == {"localizer": name}
        assert set(info["backend_localizers"]) == {"yolo"}
        assert "state_dict" not in info["backend_localizers"]["yolo"]
        # the predictor is shared
        for a, b in zip(model.predictor.state_dict().values(),
                        default.predictor.state_dict().values(), strict=True):  # fmt: skip
            torch.testing.assert_close(a, b)
