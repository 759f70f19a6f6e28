"""The least time the released architecture's matrix products can take on this CPU.

    python benchmarks/model_floor.py [--tracks 16] [--threads 1 2] [--repeats 200]

For ``--tracks`` tracks, every matrix product of one ``localize`` (4 steps) + ``predict``
(4 + 6 tokens) is timed alone with each kernel this torch build has: float32 (MKL),
bfloat16 (oneDNN, AMX where the CPU has it) with weights as given and pre-packed once, and
int8 x int8 -> int32 (``torch._int_mm``; the product only, without quantising anything, so
it flatters int8). The fastest repeat of the fastest kernel per product, summed over the
model, is a lower bound on any implementation of this architecture that computes its
products as products: attention, layer norms, residuals and the Python around them come on
top. Compare it with ``benchmarks/model.py``.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import torch
import torch.nn.functional as F

from mtvideo.model.lean import _Linear
from mtvideo.model.localizer import N_OUT, LocalizerConfig
from mtvideo.model.predictor import PredictorConfig


def products(tracks: int, obs_steps: int = 4) -> list[tuple[str, int, int, int]]:
    """(module, rows M, inputs K, outputs N) of every matrix product, with repeats."""
    lc, pc = LocalizerConfig(), PredictorConfig()
    m = tracks * obs_steps
    d, ff, hh = lc.d_model, lc.dim_feedforward, lc.head_hidden
    loc = [(m, 34, d)] + [(m, d, 3 * d), (m, d, d), (m, d, ff), (m, ff, d)] * lc.n_layers
    loc += [(m, d, hh), (m, hh, hh), (m, hh, N_OUT)]
    n_tok = tracks * (pc.obs_len + pc.pred_len)
    d, ff = pc.d_model, pc.dim_feedforward
    layers = pc.n_local_layers + pc.n_global_layers
    pred = [(n_tok, 2, d)] + [
        (n_tok, d, 3 * d),
        (n_tok, d, d),
        (n_tok, d, ff),
        (n_tok, ff, d),
    ] * layers
    pred += [(tracks * pc.pred_len, d, 2)]
    return [("localizer", *s) for s in loc] + [("predictor", *s) for s in pred]


def best_time(fn, repeats: int) -> float:
    for _ in range(10):
        fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def kernels(M: int, K: int, N: int) -> dict[str, object]:
    """The ways this build can compute an (M, K) x (K, N) product, as zero-argument calls."""
    x, w, b = torch.randn(M, K), torch.randn(N, K), torch.randn(N)
    xb, wb, bb = x.bfloat16(), w.bfloat16(), b.bfloat16()
    packed = _Linear(wb, bb)
    out = {
        "fp32": lambda: F.linear(x, w, b),
        "bf16": lambda: F.linear(xb, wb, bb),
        "bf16 packed": lambda: packed(xb),
    }
    if M > 16 and K % 8 == 0 and N % 8 == 0:  # torch._int_mm's shape rules on the CPU
        xi = torch.randint(-127, 128, (M, K), dtype=torch.int8)
        wi = torch.randint(-127, 128, (K, N), dtype=torch.int8)
        out["int8"] = lambda: torch._int_mm(xi, wi)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", type=int, default=16)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()

    from rich.console import Console
    from rich.table import Table

    console = Console(width=max(Console().width, 120))
    shapes = Counter(products(args.tracks))
    flops = sum(2 * M * K * N * n for (_, M, K, N), n in shapes.items())
    for threads in args.threads:
        torch.set_num_threads(threads)
        table = Table(title=f"Matrix products of {args.tracks} tracks, {threads} threads")
        for col in ("module", "M x K x N", "times", "fp32", "bf16", "bf16 packed", "int8",
                    "best (ms, all times)"):  # fmt: skip
            table.add_column(col, justify="right")
        totals: Counter = Counter()
        per_kernel: Counter = Counter()  # one kernel throughout (int8: where it applies)
        for (module, M, K, N), n in sorted(shapes.items()):
            found = {k: best_time(f, args.repeats) for k, f in kernels(M, K, N).items()}
            fastest = min(found.values()) * n * 1e3
            totals[module] += fastest
            for k in ("fp32", "bf16", "bf16 packed", "int8"):
                per_kernel[k] += found.get(k, min(found.values())) * n * 1e3
            cells = [f"{found[k] * 1e6:.0f} us" if k in found else "-"
                     for k in ("fp32", "bf16", "bf16 packed", "int8")]  # fmt: skip
            table.add_row(module, f"{M}x{K}x{N}", str(n), *cells, f"{fastest:.2f}")
        total = sum(totals.values())
        table.add_section()
        for module, t in totals.items():
            table.add_row(module, "", "", "", "", "", "", f"{t:.2f}")
        cells = [f"{per_kernel[k]:.2f} ms" for k in ("fp32", "bf16", "bf16 packed", "int8")]
        table.add_row("one kernel", "", "", *cells, "")
        table.add_row("floor", f"{flops / 1e9:.2f} GFLOP", "", "", "", "", "",
                      f"{total:.2f}", style="bold")  # fmt: skip
        console.print(table)
        console.print(f"{threads} threads: at least {total:.2f} ms for the products alone "
                      f"({flops / total / 1e6:.0f} GFLOP/s)")  # fmt: skip


if __name__ == "__main__":
    main()
