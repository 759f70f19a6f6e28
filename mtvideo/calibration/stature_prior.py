"""The stature prior of the people refinement: a mixture that children and odd people cannot drag.

Each person's log stature ``log H`` is tied to the prior by one residual row. A Gaussian row
(even under the soft-L1 loss) pulls a 1.2 m child towards 1.70 m with the same force as a tall
adult, and the camera absorbs that pull. Here the row is the negative log-likelihood of a
mixture of two normals in ``d = log H - log 1.70``, both centred on the prior: the adults
(weight :data:`ADULT_SHARE`, the prior's own spread) and a broad component
(:data:`BROAD_LOG_SD`) for children, sitting people and bad tracks. Written as the residual
``r = sign(d) sqrt(2 (nll(d) - nll(0)))``, least squares minimises the mixture's negative
log-likelihood exactly, so the row must not pass through the robust loss again (the refinement
keeps it linear, :func:`mtvideo.calibration.sparse_lm.solve`'s ``plain`` rows). Far from the
adults the pull is the broad component's: on a 1.2-1.3 m child an eighth to a seventh of the
soft-L1 Gaussian row's, while a 1.85-1.95 m adult is pulled about as hard as before.

``r = d sqrt(g(d))`` with ``g = 2 (nll(d) - nll(0)) / d²``, and ``dr/dd = c(d) / sqrt(g(d))``
where ``c`` is the two precisions weighed by their responsibilities; both stay finite at
``d = 0`` (``g = c = `` the mixture's curvature there).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import expit

#: The form of the stature row: "mixture" (this module, fitted without the robust loss),
#: "mixture-soft-l1" (the same rows under the refinement's soft-L1 loss too: measured, it lost
#: on the simulator, docs/calibration.md) or "gauss" (``d`` over the prior's spread, under the
#: soft-L1 loss like every other row: the prior before the mixture).
FORM = "mixture"
#: Weight of the adults' component: the simulator's mix of 85 % adults and 15 % children
#: (``synth.skeleton.sample_heights``), a choice checked on the simulator's seed 0.
ADULT_SHARE = 0.85
#: Spread (log statures) of the broad component: the root mean square of ``log(H / 1.70)``
#: over the simulator's children (uniform 1.1-1.5 m), 0.286.
BROAD_LOG_SD = 0.29
#: Below this ``u = d² / (2 sd²)`` the value at ``d = 0`` is used (``d²`` would underflow).
_SMALL_U = 1e-30


def _parts(d: np.ndarray, sd: float) -> tuple[np.ndarray, np.ndarray]:
    """(g, c) of the module's docstring at deviations ``d`` (log statures), adults' spread
    ``sd``."""
    d = np.asarray(d, np.float64)
    w_adult = ADULT_SHARE / sd
    w_broad = (1.0 - ADULT_SHARE) / BROAD_LOG_SD
    log_a = math.log(w_adult / (w_adult + w_broad))  # the adults' share of the density at 0
    log_b = math.log(w_broad / (w_adult + w_broad))
    u, v = d * d / (2.0 * sd * sd), d * d / (2.0 * BROAD_LOG_SD**2)
    # nll(d) - nll(0); near d = 0 through expm1 and log1p, which do not cancel
    near = -np.log1p(math.exp(log_a) * np.expm1(-u) + math.exp(log_b) * np.expm1(-v))
    nll = np.where(u < 1.0, near, -np.logaddexp(log_a - u, log_b - v))
    adult = expit((log_a - u) - (log_b - v))  # the adults' responsibility at d
    c = adult / sd**2 + (1.0 - adult) / BROAD_LOG_SD**2
    at_zero = math.exp(log_a) / sd**2 + math.exp(log_b) / BROAD_LOG_SD**2
    small = u < _SMALL_U
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(small, at_zero, 2.0 * nll / np.where(small, 1.0, d * d))
    return np.maximum(g, 1e-300), c


def residual(d: np.ndarray, sd: float) -> np.ndarray:
    """The stature rows ``sign(d) sqrt(2 (nll(d) - nll(0)))`` at deviations ``d``."""
    g, _ = _parts(d, sd)
    return np.asarray(d, np.float64) * np.sqrt(g)


def derivative(d: np.ndarray, sd: float) -> np.ndarray:
    """d residual / d d, exact (the chain rule through ``r² = 2 (nll(d) - nll(0))``)."""
    g, c = _parts(d, sd)
    return c / np.sqrt(g)
