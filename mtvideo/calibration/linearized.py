"""The uncertainty of a people fit from its Jacobian, without refitting: each person's influence.

Refitting the camera on people drawn with replacement (the bootstrap over people) costs one
bundle adjustment per replicate. Linearised about the solution, a refit with person ``c`` counted
``w_c`` times moves the camera by ``-A Σ_c (w_c - 1) s_c``, where ``s_c`` is person ``c``'s share
of the cost's gradient (all their residuals: reprojections, stature and facing priors) and ``A``
the camera's rows of the inverse Gauss-Newton Hessian. :func:`person_influence` returns
``u_c = A s_c`` for every person once; a bootstrap replicate is then a weighted sum of ``T``
vectors, so thousands cost less than one refit. This is the cluster-robust ("sandwich")
covariance of the camera, with people as the clusters.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix, diags
from scipy.sparse.linalg import splu

#: Relative damping added to the Hessian's diagonal (keeps a nearly free nuisance solvable).
_DAMPING = 1e-9


def robust_scores(
    fun: np.ndarray, loss: str, f_scale: float, plain: np.ndarray | None = None
) -> np.ndarray:
    """Per residual, the factor that turns a row of least_squares' loss-scaled Jacobian into
    that residual's gradient share: ``rho'(z) f / sqrt(rho'(z) + 2 z rho''(z))``; the rows
    ``plain`` (indices) were fitted without the robust loss (``sparse_lm.solve``)."""
    if loss == "linear":
        return fun.copy()
    if loss == "soft_l1":
        z = (fun / f_scale) ** 2
        out = fun * (1.0 + z) ** 0.25
        if plain is not None:
            out[plain] = fun[plain]
        return out
    raise ValueError(f"no linearised uncertainty for loss {loss!r}")


def person_influence(
    jac,
    fun: np.ndarray,
    cluster: np.ndarray,
    n_clusters: int,
    columns: np.ndarray,
    loss: str,
    f_scale: float,
    plain: np.ndarray | None = None,
) -> np.ndarray:
    """(n_clusters, len(columns)): each person's influence ``A s_c`` on the parameters
    ``columns``, from least_squares' loss-scaled Jacobian ``jac`` (sparse, M × P) and residuals
    ``fun`` (M,) at the solution; ``cluster`` (M,) names each residual's person (-1: a prior of
    no person); ``plain`` the rows fitted without the robust loss."""
    J = csc_matrix(jac)
    H = (J.T @ J).tocsc()
    d = H.diagonal()
    H = H + diags(_DAMPING * np.maximum(d, d.max() * 1e-12 + 1e-300))
    E = np.zeros((H.shape[0], len(columns)))
    E[columns, np.arange(len(columns))] = 1.0
    X = splu(H.tocsc()).solve(E)  # columns of H⁻¹ = rows of A (H is symmetric)
    Z = np.asarray(J @ X) * robust_scores(fun, loss, f_scale, plain)[:, None]
    out = np.zeros((n_clusters, len(columns)))
    keep = cluster >= 0
    np.add.at(out, cluster[keep], Z[keep])
    return out


def replicates(influence: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, K) parameter shifts of ``n`` bootstrap replicates over the people (multinomial
    weights), to add to the estimate."""
    t = len(influence)
    if t == 0 or n <= 0:
        return np.zeros((0, influence.shape[1]))
    weights = rng.multinomial(t, np.full(t, 1.0 / t), size=n) - 1.0
    return -weights @ influence
