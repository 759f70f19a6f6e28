"""A robust Levenberg-Marquardt run to convergence, with an exact sparse solve per step.

The people refinement has about a thousand parameters (every observation's ground point), but
each residual touches only the camera, one ground point and one person. SciPy's ``trf`` with
its iterative ``lsmr`` step crawls along the flat valley of focal length against distance and
needed up to 180 evaluations, so its evaluations were capped, and a capped solver stops wherever
it is: its answer moved with noise far below the keypoints' own. Here each step solves the
damped normal equations exactly (a sparse LU of ``JᵀWJ``: the ground points' 2×2 blocks give
little fill-in), so the valley costs a few Gauss-Newton steps, and the loop runs until the cost
stops falling: a converged, deterministic answer.

The robust loss enters as SciPy's does: the gradient ``Jᵀ ρ' f`` and the curvature
``Jᵀ (ρ' + 2zρ'') J``, so the fixed points are the robust cost's stationary points; bounds are
boxes, enforced by fixing a parameter at the bound its step would cross and solving for the
others again.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix, diags
from scipy.sparse.linalg import splu

#: Relative cost decrease below which an accepted step counts as converged.
_FTOL = 1e-10
#: Most evaluations per run: the simulator's cameras converge in 10–80; a run that reaches it
#: crawls along a valley the people do not pin down (on the example clip's first 40 frames,
#: towards a level camera that falls back), and its cost stays bounded.
MAX_STEPS = 100
#: Starting damping, relative to the normal matrix's diagonal.
_LAMBDA0 = 1e-3


@dataclass(frozen=True)
class Solution:
    """What ``least_squares`` reports that the callers use: ``x``, the raw residuals ``fun``,
    ``jac`` scaled for the loss (``jacᵀ jac`` is the Gauss-Newton Hessian of the robust cost,
    as SciPy's), the number of steps, and the robust cost at ``x`` (for comparing models)."""

    x: np.ndarray
    fun: np.ndarray
    jac: csr_matrix
    nfev: int
    converged: bool
    cost: float = math.nan


def _robust(f: np.ndarray, loss: str, f_scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per residual (cost, ρ'(z), ρ'(z) + 2zρ''(z)), with SciPy's scaling of the loss."""
    if loss == "linear":
        one = np.ones_like(f)
        return 0.5 * f * f, one, one
    if loss == "soft_l1":
        with np.errstate(over="ignore"):  # a wild trial step: infinite cost, rejected
            z = (f / f_scale) ** 2
            s = np.sqrt(1.0 + z)
            return f_scale**2 * (s - 1.0), 1.0 / s, 1.0 / (s * s * s)
    raise ValueError(f"unknown loss {loss!r}")


def _loss(
    f: np.ndarray, loss: str, f_scale: float, plain: np.ndarray | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """(cost, ρ'(z), ρ'(z) + 2zρ''(z)) of residuals ``f``; the ``plain`` rows (indices) keep
    a linear loss whatever ``loss`` is (a residual that is already a negative log-likelihood,
    :mod:`mtvideo.calibration.stature_prior`)."""
    cost, w, curv = _robust(f, loss, f_scale)  # fresh arrays: set in place
    if plain is not None and len(plain) and loss != "linear":
        cost[plain], w[plain], curv[plain] = 0.5 * f[plain] ** 2, 1.0, 1.0
    return float(np.sum(cost)), w, curv


def _step(
    H: csc_matrix, g: np.ndarray, lam: float, fixed: np.ndarray, fixed_step: np.ndarray
) -> tuple[np.ndarray, float]:
    """The damped Gauss-Newton step of the model ``g·δ + ½ δᵀHδ`` with the ``fixed``
    parameters moved by ``fixed_step`` (to their bounds, or not at all) and the others free;
    and the decrease the model predicts for it."""
    free = ~fixed
    step = np.where(fixed, fixed_step, 0.0)
    Hff = H[free][:, free]
    rhs = g[free] + H[free][:, fixed] @ step[fixed]
    d = Hff.diagonal()
    d = np.maximum(d, d.max() * 1e-12 + 1e-300)
    step[free] = -splu((Hff + diags(lam * d)).tocsc()).solve(rhs)
    predicted = -float(g @ step) - 0.5 * float(step @ (H @ step))
    return step, predicted


def _bounded_step(
    J: csr_matrix,
    w: np.ndarray,
    curv: np.ndarray,
    f: np.ndarray,
    lam: float,
    x: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
) -> tuple[np.ndarray, float]:
    """A step of the gradient ``Jᵀ ρ' f`` and curvature ``Jᵀ (ρ' + 2zρ'') J`` that keeps the
    box: a parameter the step would carry across its bound is fixed there and the others are
    solved again (a projected Gauss-Newton step). Clipping instead bends the step off the
    model, which then rejects every other step: the lens at its pinhole bound crawled for
    hundreds of steps."""
    lo, hi = bounds
    Jc = csc_matrix(J)
    H = (Jc.T @ diags(curv) @ Jc).tocsc()  # Triggs' correction of the loss, as SciPy's
    g = Jc.T @ (w * f)
    fixed = np.zeros(len(x), bool)
    fixed_step = np.zeros(len(x))
    for _ in range(4):
        step, predicted = _step(H, g, lam, fixed, fixed_step)
        above, below = ~fixed & (x + step > hi), ~fixed & (x + step < lo)
        if not (above.any() or below.any()):
            break
        fixed |= above | below
        fixed_step = np.where(above, hi - x, np.where(below, lo - x, fixed_step))
    return step, predicted


def solve(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], csr_matrix],
    x0: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    loss: str = "soft_l1",
    f_scale: float = 1.0,
    max_steps: int = MAX_STEPS,
    plain: np.ndarray | None = None,
) -> Solution:
    """Minimise ``Σ ρ(fun(x)²)`` from ``x0`` within the box ``bounds`` until the cost stops
    falling (relative decrease below ``_FTOL``) or ``max_steps`` evaluations; the rows
    ``plain`` (indices) count as squares, without the robust loss."""
    lo, hi = bounds
    x = np.clip(np.asarray(x0, np.float64), lo, hi)
    f = fun(x)
    cost, w, curv = _loss(f, loss, f_scale, plain)
    J = jac(x)
    lam, nu, nfev, converged = _LAMBDA0, 2.0, 1, False
    while nfev < max_steps:
        step, predicted = _bounded_step(J, w, curv, f, lam, x, (lo, hi))
        trial = np.clip(x + step, lo, hi)
        with np.errstate(over="ignore", invalid="ignore"):  # a wild trial: non-finite, rejected
            f_new = fun(trial)
        nfev += 1
        cost_new, w_new, curv_new = _loss(f_new, loss, f_scale, plain)
        gain = (cost - cost_new) / predicted if predicted > 0 else -1.0
        if np.isfinite(cost_new) and cost_new <= cost and gain > 0:
            done = cost - cost_new <= _FTOL * max(cost, 1e-300)
            x, f, cost, w, curv = trial, f_new, cost_new, w_new, curv_new
            J = jac(x)
            # Nielsen's damping update: trust the model as far as it predicted the decrease
            lam = max(lam * max(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3), 1e-12)
            nu = 2.0
            if done or predicted <= _FTOL * max(cost, 1e-300):
                converged = True
                break
        else:
            lam *= nu
            nu *= 2.0
            if lam > 1e12:  # no step lowers the cost: a minimum to machine precision
                converged = True
                break
    scaled = diags(np.sqrt(curv)) @ J
    return Solution(x=x, fun=f, jac=csr_matrix(scaled), nfev=nfev, converged=converged, cost=cost)
