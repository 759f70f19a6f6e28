"""Train the noise-aware MT predictor on real ETH/UCY motion and put it beside a localizer.

    python scripts/train_predictor.py --out runs/train/MTP.pt [--localizer CKPT]
        [--eth-ucy ../shared/data/eth_ucy] [--steps 3000] [--seed 1]

The localizer (and the time base) come from ``--localizer`` (default: the shipped weights); the
predictor is the released architecture with the residual over constant velocity, the noise input
and the canonical frame (``mtvideo.model.predictor``), trained from scratch as
``mtvideo.model.motion_training`` describes. One torch thread; deterministic for a seed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from mtvideo.model.checkpoint import load_checkpoint, load_model, make_module, save_checkpoint
from mtvideo.model.motion_training import (
    PREDICTOR_CONFIG,
    TRAIN_SCENES,
    VAL_SCENES,
    MotionSettings,
    train_on_motion,
    windows_of,
)
from mtvideo.model.mt import MonoTransmotion

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--localizer", type=Path, default=None)
    parser.add_argument("--eth-ucy", type=Path, default=REPO.parent / "shared/data/eth_ucy")
    parser.add_argument("--steps", type=int, default=MotionSettings.steps)
    parser.add_argument("--lr", type=float, default=MotionSettings.lr)
    parser.add_argument("--seed", type=int, default=MotionSettings.seed)
    parser.add_argument("--speed-max", type=float, default=MotionSettings.speed_max)
    args = parser.parse_args()
    torch.set_num_threads(1)

    if args.localizer is None:
        base, history = load_model(None), []
    else:
        base, payload = load_checkpoint(args.localizer)
        history = list(payload.get("history", []))
    obs, pred, dt = base.obs_len, base.pred_len, base.step_s
    config = {**PREDICTOR_CONFIG, "obs_len": obs, "pred_len": pred}
    torch.manual_seed(args.seed)  # the initial weights too: the run repeats bit for bit
    predictor = make_module("predictor", "transformer", config)
    train = windows_of(args.eth_ucy, TRAIN_SCENES, obs, pred, dt)
    val = windows_of(args.eth_ucy, VAL_SCENES, obs, pred, dt)
    settings = MotionSettings(
        steps=args.steps, lr=args.lr, seed=args.seed, speed_max=args.speed_max
    )
    t0 = time.perf_counter()

    def report(step: int, clean: tuple, noisy: tuple) -> None:
        m = (time.perf_counter() - t0) / 60
        exact, noise = "/".join(f"{v:.4f}" for v in clean), "/".join(f"{v:.4f}" for v in noisy)
        print(f"step {step:5d}  val ADE/FDE exact {exact}  0.3 m noise {noise}  ({m:.1f} min)")

    print(f"{len(train)} training windows ({', '.join(TRAIN_SCENES)}), {len(val)} validation")
    entry = train_on_motion(predictor, train, val, settings, on_validate=report)
    model = MonoTransmotion(base.localizer, predictor)
    model.step_s = dt
    save_checkpoint(args.out, model, [*history, entry])
    print(f"best step {entry['best_step']} ({entry['best_metric']:.4f}); wrote {args.out}")


if __name__ == "__main__":
    main()
