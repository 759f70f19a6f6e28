"""Does single-person motion learned on some ETH/UCY scenes transfer to an unseen scene?

    python benchmarks/eth_transfer.py [--iterations 4000]

The results table shows that no MT predictor trained on the other scenes beats constant velocity
(CV) on a held-out scene by more than a hair. This script asks whether any predictor of the same
inputs could, using two learners that are cheap to train to convergence: ridge regression and an
MLP. Both predict a correction to CV from the 4 observed steps, expressed in the frame of the
last step (heading along +x), so they start from CV and need not learn rotation invariance.
Each is trained on the other scenes (leave one scene out, obs 4 / pred 6 at 2 Hz, true
positions) and scored both on its training scenes and on the held-out scene.

The table reads: on the training scenes both learners beat CV by a few per cent (they do find
structure); on the held-out scene the same models are no better, or worse, than CV. What they
learn is how the people of *those* scenes deviate from a straight line, and that differs from
scene to scene.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
OBS, PRED = 4, 6


def heading_frame(windows: np.ndarray) -> np.ndarray:
    """Windows (N, 10, 2) relative to the last observed step, rotated so that step points at +x
    (unrotated when the person stands still)."""
    rel = windows - windows[:, OBS - 1 : OBS]
    v = rel[:, OBS - 1] - rel[:, OBS - 2]
    n = np.linalg.norm(v, axis=1, keepdims=True)
    u = np.where(n > 0.05, v / np.maximum(n, 1e-9), [1.0, 0.0])
    rot = np.stack([np.stack([u[:, 0], u[:, 1]], -1), np.stack([-u[:, 1], u[:, 0]], -1)], 1)
    return np.einsum("nij,ntj->nti", rot, rel)


def constant_velocity(rel: np.ndarray) -> np.ndarray:
    """The project's constant-velocity baseline on the observed part of (N, 10, 2) windows."""
    from mtvideo.model.baselines import constant_velocity as extrapolate

    return extrapolate(torch.from_numpy(np.ascontiguousarray(rel[:, :OBS])), PRED).numpy()


def ade_fde(pred: np.ndarray, rel: np.ndarray) -> tuple[float, float]:
    err = np.linalg.norm(pred - rel[:, OBS:], axis=-1)
    return float(err.mean()), float(err[:, -1].mean())


def features(rel: np.ndarray) -> np.ndarray:
    return rel[:, : OBS - 1].reshape(len(rel), -1)  # the last observed step is the origin


def fit_ridge(train: np.ndarray, lam: float = 1.0):
    a = np.c_[features(train), np.ones(len(train))]
    y = (train[:, OBS:] - constant_velocity(train)).reshape(len(train), -1)
    w = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ y)

    def predict(rel: np.ndarray) -> np.ndarray:
        corr = np.c_[features(rel), np.ones(len(rel))] @ w
        return constant_velocity(rel) + corr.reshape(-1, PRED, 2)

    return predict


def fit_mlp(train: np.ndarray, iterations: int, seed: int = 0):
    torch.manual_seed(seed)
    x = torch.as_tensor(features(train), dtype=torch.float32)
    base = torch.as_tensor(constant_velocity(train), dtype=torch.float32)
    y = torch.as_tensor(train[:, OBS:], dtype=torch.float32)
    net = torch.nn.Sequential(
        torch.nn.Linear(x.shape[1], 256),
        torch.nn.ReLU(),
        torch.nn.Linear(256, 256),
        torch.nn.ReLU(),
        torch.nn.Linear(256, PRED * 2),
    )
    torch.nn.init.zeros_(net[-1].weight)  # starts at constant velocity
    torch.nn.init.zeros_(net[-1].bias)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(iterations):
        b = torch.randint(0, len(x), (256,), generator=gen)
        out = base[b] + net(x[b]).view(-1, PRED, 2)
        loss = torch.linalg.vector_norm(out - y[b], dim=-1).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    @torch.no_grad()
    def predict(rel: np.ndarray) -> np.ndarray:
        xs = torch.as_tensor(features(rel), dtype=torch.float32)
        return constant_velocity(rel) + net(xs).view(-1, PRED, 2).numpy()

    return predict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--eth-ucy", type=Path, default=SHARED / "eth_ucy")
    parser.add_argument("--iterations", type=int, default=4000, help="MLP steps of 256 windows")
    args = parser.parse_args()
    torch.set_num_threads(1)

    from rich.console import Console
    from rich.table import Table

    from mtvideo.synth.trajectories import loso_folds

    table = Table(title="ETH/UCY leave one scene out, true positions: ADE (m), and vs CV")
    for col in ("held-out scene", "learner", "training scenes", "vs CV", "held-out scene ",
                "vs CV ", "held-out FDE"):  # fmt: skip
        table.add_column(col, justify="right")
    t0 = time.perf_counter()
    for held, train_w, test_w in loso_folds(args.eth_ucy):
        train, test = heading_frame(train_w), heading_frame(test_w)
        cv_train = ade_fde(constant_velocity(train), train)[0]
        cv_test, cv_fde = ade_fde(constant_velocity(test), test)
        table.add_row(held, "constant velocity", f"{cv_train:.3f}", "", f"{cv_test:.3f}", "",
                      f"{cv_fde:.3f}")  # fmt: skip
        for name, model in (("ridge", fit_ridge(train)), ("MLP", fit_mlp(train, args.iterations))):
            tr = ade_fde(model(train), train)[0]
            te, fde = ade_fde(model(test), test)
            gain_tr = f"{100 * (tr / cv_train - 1):+.1f} %"
            gain_te = f"{100 * (te / cv_test - 1):+.1f} %"
            table.add_row("", name, f"{tr:.3f}", gain_tr, f"{te:.3f}", gain_te, f"{fde:.3f}")
        table.add_section()
    console = Console()
    console.print(table)
    console.print(f"{time.perf_counter() - t0:.0f} s; negative % = better than constant velocity")


if __name__ == "__main__":
    main()
