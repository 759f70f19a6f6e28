"""MonoTransmotion on the CPU: inference time per batch of tracks, and training throughput.

    python benchmarks/model.py [--threads 2] [--repeats 50] [--batches 1 16 64]

Inference is what the pipeline does per frame: ``localize`` (4 observed steps of 17 keypoints,
causal) then ``predict`` (4 -> 6 steps) for B tracks, with the shipped weights, in float32 and
in bfloat16 (``load_model(..., precision="bf16")``). Times are the median over ``--repeats`` after
a warm-up, and the best repeat. Training throughput
is sequences/s of stage L (batch 512 as released), stage T (batch 32; the frozen localizer's
estimates are computed once, outside the timing) and stage LT (batch 32, both modules) on the
toy dataset.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np
import torch


def time_inference(mt, data, batch: int, repeats: int) -> dict[str, float]:
    """Median and best time (ms) of localize, predict and both, for ``batch`` tracks."""
    idx = np.arange(batch) % len(data)
    kps, K = data.keypoints[idx, :4], data.K[idx]
    for _ in range(3):
        mt.predict(mt.localize(kps, K).xyz_cam[..., [0, 2]])
    loc_t, pred_t, tot_t = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        loc = mt.localize(kps, K)
        t1 = time.perf_counter()
        mt.predict(loc.xyz_cam[..., [0, 2]])
        t2 = time.perf_counter()
        loc_t.append(t1 - t0)
        pred_t.append(t2 - t1)
        tot_t.append(t2 - t0)
    med = statistics.median
    return {
        "loc": med(loc_t) * 1e3,
        "pred": med(pred_t) * 1e3,
        "total": med(tot_t) * 1e3,
        "best": min(tot_t) * 1e3,
    }


def time_training(stage: str, batch: int, n_batches: int) -> float:
    from mtvideo.model import build_model
    from mtvideo.model.toy import make_toy_dataset
    from mtvideo.model.train import STAGE_DEFAULTS, train

    n = batch * n_batches
    train_data, val_data = make_toy_dataset(n, seed=1), make_toy_dataset(32, seed=2)
    mt = build_model()
    settings = replace(STAGE_DEFAULTS[stage], epochs=1, batch_size=batch)
    result = train(mt, stage, train_data, val_data, settings)
    return result.sequences_per_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1 is steadiest)")
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 16, 64])
    parser.add_argument(
        "--precision", nargs="+", default=["fp32", "bf16"], choices=["fp32", "bf16"]
    )
    parser.add_argument("--train-batches", type=int, default=3, help="batches per training run")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from rich.console import Console
    from rich.table import Table

    from mtvideo.model import load_model
    from mtvideo.model.toy import make_toy_dataset

    data = make_toy_dataset(64, seed=0)
    title = f"MonoTransmotion inference (localize + predict), CPU, {args.threads} threads"
    table = Table(title=title)
    cols = (
        "precision",
        "tracks",
        "localize (ms)",
        "predict (ms)",
        "total (ms)",
        "best (ms)",
        "per track (ms)",
    )
    for col in cols:
        table.add_column(col, justify="right")
    for precision in args.precision:
        mt = load_model(None, precision=precision)
        for b in args.batches:
            r = time_inference(mt, data, b, args.repeats)
            cells = [r["loc"], r["pred"], r["total"], r["best"]]
            total = f"{r['total'] / b:.3f}"
            table.add_row(precision, str(b), *(f"{c:.2f}" for c in cells), total)
    console = Console(width=max(Console().width, 120))
    console.print(table)
    console.print(
        "times are medians over the repeats; 'best' is the fastest repeat (the one "
        "least disturbed by other processes)"
    )

    train_table = Table(title="Training throughput, CPU (toy data, released batch sizes)")
    for col in ("stage", "batch", "sequences/s"):
        train_table.add_column(col, justify="right")
    for stage, batch in (("localizer", 512), ("predictor", 32), ("joint", 32)):
        sps = time_training(stage, batch, args.train_batches)
        train_table.add_row(stage, str(batch), f"{sps:.0f}")
    console.print(train_table)


if __name__ == "__main__":
    main()
