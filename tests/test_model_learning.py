"""A short training run on pinhole-projected skeletons must learn, not just run."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from mtvideo.errors import InputError
from mtvideo.model import LocalizerConfig, build_model
from mtvideo.model.batches import prepare
from mtvideo.model.evaluate import evaluate
from mtvideo.model.geometry import cam_to_world, world_to_cam
from mtvideo.model.toy import make_toy_dataset
from mtvideo.model.train import TrainSettings, train


def _trivial_ade(train_data, val_data) -> float:
    """Every frame at the mean training position in the camera frame (BEV error, metres)."""
    t, v = prepare(train_data).targets, prepare(val_data).targets
    mean = world_to_cam(t.pos_world, t.R_world_from_cam, t.cam_center)[t.valid].mean(0)
    est = cam_to_world(mean.expand_as(v.pos_world), v.R_world_from_cam, v.cam_center)
    return float((est[..., :2] - v.pos_world[..., :2]).norm(dim=-1)[v.valid].mean())


def test_localizer_learns_well_below_a_trivial_baseline():
    torch.set_num_threads(1)
    train_data, val_data = make_toy_dataset(1500, seed=1), make_toy_dataset(300, seed=2)
    # the released architecture, narrower so that the run takes seconds
    cfg = LocalizerConfig(d_model=64, n_layers=2, dim_feedforward=256, head_hidden=256)
    model = build_model(localizer_config=cfg)
    before = evaluate(model, val_data).overall.loc_ade
    result = train(
        model, "localizer", train_data, val_data, TrainSettings(epochs=12, batch_size=64, lr=1e-3)
    )
    after = evaluate(model, val_data).overall
    trivial = _trivial_ade(train_data, val_data)
    print(
        f"loc ADE: untrained {before:.2f} m, trivial {trivial:.2f} m, trained {after.loc_ade:.2f} m"
    )
    assert result.best_epoch >= 0
    assert after.loc_ade == result.best_metric  # the kept weights are the best validation epoch
    assert trivial > 5.0
    assert after.loc_ade < 0.4 * trivial
    assert after.dist_err < 0.4 * trivial
    assert result.epochs[result.best_epoch].improved


def test_stage_t_freezes_and_stage_lt_moves_the_localizer():
    torch.set_num_threads(1)
    small = LocalizerConfig(d_model=32, n_layers=1, dim_feedforward=64, head_hidden=64)
    pred_cfg = {"d_model": 16, "n_heads": 2, "n_local_layers": 1, "n_global_layers": 1,
                "dim_feedforward": 32}  # fmt: skip
    model = build_model(localizer_config=small, predictor_config=pred_cfg)
    train_data, val_data = make_toy_dataset(64, seed=4), make_toy_dataset(16, seed=5)

    def loc_state():
        return {k: v.clone() for k, v in model.localizer.state_dict().items()}

    before = loc_state()
    train(model, "predictor", train_data, val_data, TrainSettings(epochs=1, batch_size=16))
    assert all(torch.equal(before[k], v) for k, v in model.localizer.state_dict().items())
    settings = TrainSettings(epochs=2, batch_size=16, lr=1e-4, lr_localizer=1e-3)
    result = train(model, "joint", train_data, val_data, settings)
    # best_epoch < 0: no epoch gave a finite validation metric and the initial weights came back
    assert result.best_epoch >= 0, [e.metric for e in result.epochs]
    moved = [k for k, v in model.localizer.state_dict().items() if not torch.equal(before[k], v)]
    assert "embed.weight" in moved


def test_clean_fraction_feeds_true_tracks_to_the_predictor():
    from mtvideo.model.losses import trajectory_loss
    from mtvideo.model.train import _traj_loss

    torch.manual_seed(0)
    pred_cfg = {"d_model": 16, "n_heads": 2, "n_local_layers": 1, "n_global_layers": 1,
                "dim_feedforward": 32}  # fmt: skip
    model = build_model(predictor_config=pred_cfg).eval()
    p = prepare(make_toy_dataset(8, seed=6))
    _, det, tgt = p.batch(torch.arange(8))
    truth = tgt.pos_world
    estimate = 1.5 * truth + torch.tensor([7.0, -3.0, 0.0])  # a localizer that is far off
    obs, pred = model.obs_len, model.pred_len
    mask = tgt.has_truth[:, obs : obs + pred]
    with torch.no_grad():
        on_truth = trajectory_loss(
            model.predict_relative(truth[:, :obs, :2]), truth[:, obs : obs + pred, :2], mask
        )
        all_clean = torch.ones(8, dtype=torch.bool)
        got = _traj_loss(model, estimate, tgt, det, obs, pred, "estimated", all_clean)
        torch.testing.assert_close(got, on_truth)
        # no clean rows: the estimate is the input and (stage T) its own future the target
        est = _traj_loss(model, estimate, tgt, det, obs, pred, "estimated", None)
        vs_truth = _traj_loss(model, estimate, tgt, det, obs, pred, "truth", None)
        assert not torch.isclose(est, on_truth) and vs_truth > on_truth + 1.0
        half = torch.arange(8) % 2 == 0
        mixed = _traj_loss(model, estimate, tgt, det, obs, pred, "truth", half)
        assert on_truth < mixed < vs_truth
    # in training, clean_fraction changes what the predictor learns from
    train_data, val_data = make_toy_dataset(64, seed=4), make_toy_dataset(16, seed=5)
    states = []
    for fraction in (0.0, 0.5):
        m = build_model(predictor_config=pred_cfg)
        m.load_state_dict(model.state_dict())
        settings = TrainSettings(epochs=1, batch_size=16, clean_fraction=fraction)
        train(m, "predictor", train_data, val_data, settings)
        states.append(m.predictor.state_dict()["out.weight"].clone())
    assert not torch.equal(states[0], states[1])


def test_keypoint_rule_zeroes_each_sequence_under_its_own_threshold():
    from mtvideo.model.train import rule_thresholds

    data = make_toy_dataset(6, seed=7)
    kps = data.keypoints.copy()
    present = kps[..., 2] > 0
    kps[..., 2] = np.where(present, np.linspace(0.05, 0.95, 17), 0.0)
    p = prepare(replace(data, keypoints=kps))
    thr = torch.tensor([0.0, 0.15, 0.5, 0.0, 0.15, 0.5])
    x = p.ruled(torch.arange(6), thr).reshape(6, -1, 17, 2)
    low = torch.as_tensor(kps[..., 2]) < thr[:, None, None]
    assert (x[low] == 0).all()
    kept = ~low & torch.as_tensor(present)
    torch.testing.assert_close(x[kept], p.x.reshape(6, -1, 17, 2)[kept])
    assert kept[2].sum() < kept[1].sum() < kept[0].sum()
    assert rule_thresholds("openpifpaf, yolo") == (0.15, 0.5)
    assert rule_thresholds("0.3") == (0.3,) and rule_thresholds("") == ()
    with pytest.raises(InputError, match="unknown pose backend 'nope'"):
        rule_thresholds("openpifpaf,nope")


def test_training_sees_the_keypoints_the_rule_leaves():
    """Confidences all below YOLO's 0.5, the first seven keypoints' highest: under its rule the
    localizer sees only those seven (the rule's floor), so the embedding's columns of the other
    ten get no gradient and stay put; without the rule, or under OpenPifpaf's 0.15, all learn."""
    torch.set_num_threads(1)
    small = LocalizerConfig(d_model=32, n_layers=1, dim_feedforward=64, head_hidden=64)
    data = make_toy_dataset(64, seed=8)
    kps = data.keypoints.copy()
    level = np.where(np.arange(17) < 7, 0.4, 0.3)
    kps[..., 2] = np.where(np.asarray(data.valid)[..., None], level, 0.0)
    data = replace(data, keypoints=kps)
    moved = {}
    for rule in ("", "yolo", "openpifpaf"):
        torch.manual_seed(0)
        model = build_model(localizer_config=small)
        before = model.localizer.embed.weight.detach().clone()
        settings = TrainSettings(epochs=1, batch_size=16, lr=1e-3, keypoint_rule=rule)
        train(model, "localizer", data, data, settings)
        changed = (before != model.localizer.embed.weight).any(0)
        moved[rule] = (bool(changed[:14].all()), bool(changed[14:].any()))
    assert moved == {"": (True, True), "yolo": (True, False), "openpifpaf": (True, True)}
    with pytest.raises(InputError, match="localizer"):
        train(model, "predictor", data, data, TrainSettings(epochs=1, keypoint_rule="yolo"))


def test_occlusion_hides_the_lower_body_over_a_run_of_steps():
    p = prepare(make_toy_dataset(64, seed=9))
    idx = torch.arange(64)
    gen = torch.Generator().manual_seed(0)
    x = p.occluded(idx, p.x, 0.5, gen).reshape(64, -1, 17, 2)
    before = p.x.reshape(64, -1, 17, 2)
    was = (before != 0).any(-1)
    now = (x != 0).any(-1)
    assert not (now & ~was).any()  # nothing appears
    torch.testing.assert_close(x[now], before[now])  # what stays is untouched
    hidden_frames = (was & ~now).any(-1)
    hit = hidden_frames.any(1)
    assert 16 < int(hit.sum()) < 48  # about half of the sequences
    y = before[..., 1]
    for b, t in zip(*torch.nonzero(hidden_frames, as_tuple=True), strict=True):
        gone, kept = was[b, t] & ~now[b, t], now[b, t]
        assert kept.any() and y[b, t][gone].min() > y[b, t][kept].max()  # below the line
        assert y[b, t][kept].min() == y[b, t][was[b, t]].min()  # the top keypoint stays
    # a run of steps: every detected step between a sequence's first and last occluded one is
    # occluded too
    for b in torch.nonzero(hit).flatten():
        steps = torch.nonzero(hidden_frames[b]).flatten()
        span = slice(int(steps.min()), int(steps.max()) + 1)
        assert hidden_frames[b, span].tolist() == p.detected[b, span].tolist()
    with pytest.raises(InputError, match="occlude_fraction"):
        train(build_model(), "localizer", make_toy_dataset(4, 1), make_toy_dataset(4, 2),
              TrainSettings(epochs=1, occlude_fraction=1.5))  # fmt: skip


def test_sparsifying_keeps_the_most_confident_keypoints_of_a_share_of_sequences():
    p = prepare(make_toy_dataset(64, seed=9))
    idx = torch.arange(64)
    gen = torch.Generator().manual_seed(0)
    x = p.sparsified(idx, p.x, 0.5, gen, most=8).reshape(64, -1, 17, 2)
    before = p.x.reshape(64, -1, 17, 2)
    was = (before != 0).any(-1)
    now = (x != 0).any(-1)
    assert not (now & ~was).any()  # nothing appears
    torch.testing.assert_close(x[now], before[now])  # what stays is untouched
    cut = (was & ~now).any(-1).any(-1)
    assert 16 < int(cut.sum()) < 48  # about half of the sequences
    conf = p.confidence.reshape(64, -1, 17)
    for b in torch.nonzero(cut).flatten():
        counts = {int(now[b, t].sum()) for t in range(now.shape[1]) if was[b, t].sum() > 8}
        assert len(counts) == 1 and 1 <= counts.pop() <= 8  # one k per sequence, every step
        for t in range(now.shape[1]):
            if now[b, t].any() and (was[b, t] & ~now[b, t]).any():
                assert conf[b, t][now[b, t]].min() >= conf[b, t][was[b, t] & ~now[b, t]].max()
    untouched = ~cut
    torch.testing.assert_close(x[untouched], before[untouched])
    with pytest.raises(InputError, match="sparse_fraction"):
        train(build_model(), "localizer", make_toy_dataset(4, 1), make_toy_dataset(4, 2),
              TrainSettings(epochs=1, sparse_fraction=-0.1))  # fmt: skip
