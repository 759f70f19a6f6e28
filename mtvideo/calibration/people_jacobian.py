"""The analytic Jacobian of the people refinement's residuals (``people._Problem``).

Finite differences cost about ten residual evaluations and a sparse assembly per step, a third of
the refinement's time; the chain rule through the projection costs one. Parameters
``x = [log f, pitch, roll, log h, X (N), Y (N), log H (T), face (2T), k1]`` as in the problem;
residual rows: every point's ``(u, v)`` over its spread, then the stature, facing and lens priors.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix

from mtvideo.calibration.geometry import rotations
from mtvideo.camera import normalized

#: the depth (metres) the refinement's projection clamps at: a point the search moves behind the
#: camera gets a large residual and no derivative through its depth, instead of a division by zero
MIN_DEPTH_M = 0.05


def _rotation_derivatives(pitch: float, roll: float) -> tuple[np.ndarray, np.ndarray]:
    """dR/dpitch and dR/droll of :func:`rotations` (its closed form differentiated)."""
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    d_pitch = np.array([[0.0, 0.0, 0.0], [-cp * sr, -cp * cr, -sp], [sp * sr, sp * cr, -cp]])
    d_roll = np.array([[-sr, -cr, 0.0], [-sp * cr, sp * sr, 0.0], [-cp * cr, cp * sr, 0.0]])
    return d_pitch, d_roll


def jacobian(prob, x: np.ndarray, face_sd: float, k1_prior_sd: float) -> csr_matrix:
    """d residuals / d x of ``prob`` (a ``people._Problem``) at ``x``, sparse; ``face_sd`` and
    ``k1_prior_sd`` are the spreads of its facing and lens priors."""
    g, X, Y, logH = prob.unpack(x)
    f, pitch, roll, h = math.exp(g[0]), g[1], g[2], math.exp(g[3])
    R = rotations(pitch, roll)
    dRp, dRr = _rotation_derivatives(pitch, roll)
    H = np.exp(logH[prob.track])
    offset = prob.offset
    if prob.n_face:
        offset = offset + prob.face_gain[:, None] * prob.face(x)[prob.track]
    P = np.c_[X[prob.obs_i], Y[prob.obs_i], prob.ratio * H - h]
    P[:, :2] += offset * H[:, None]
    cam = P @ R
    free_z = cam[:, 2] > MIN_DEPTH_M  # the projection clamps z there: no derivative through it
    z = np.where(free_z, cam[:, 2], MIN_DEPTH_M)
    xn, yn = normalized(cam, MIN_DEPTH_M)
    k1 = prob.k1(x)
    rr = xn**2 + yn**2
    gain = 1.0 + k1 * rr
    a, b, c = gain + 2 * k1 * xn**2, 2 * k1 * xn * yn, gain + 2 * k1 * yn**2
    scale = f / prob.sigma

    def uv_of(dcam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dz = np.where(free_z, dcam[:, 2], 0.0)
        dx, dy = (dcam[:, 0] - xn * dz) / z, (dcam[:, 1] - yn * dz) / z
        return scale * (a * dx + b * dy), scale * (b * dx + c * dy)

    npt = len(prob.obs_i)
    cols, vals = [], []

    def add(col: np.ndarray, dcam: np.ndarray) -> None:
        du, dv = uv_of(dcam)
        cols.append(col)
        vals.append((du, dv))

    n, t = prob.n, prob.t
    cols.append(np.zeros(npt, np.int64))  # log f
    vals.append((xn * gain * scale, yn * gain * scale))
    add(np.full(npt, 1), P @ dRp)
    add(np.full(npt, 2), P @ dRr)
    add(np.full(npt, 3), np.outer(-h * np.ones(npt), R[2]))
    add(4 + prob.obs_i, np.outer(np.ones(npt), R[0]))
    add(4 + n + prob.obs_i, np.outer(np.ones(npt), R[1]))
    dP_H = np.c_[offset * H[:, None], prob.ratio * H]
    add(4 + 2 * n + prob.track, dP_H @ R)
    if prob.n_face:
        face0 = 4 + 2 * n + t
        for k in range(2):
            add(face0 + 2 * prob.track + k, np.outer(prob.face_gain * H, R[k]))
    if prob.n_lens:
        cols.append(np.full(npt, prob._lens_col))
        vals.append((scale * xn * rr, scale * yn * rr))
    rows_u = 2 * np.arange(npt)
    row = np.concatenate([np.r_[rows_u, rows_u + 1] for _ in cols])
    col = np.concatenate([np.r_[cc, cc] for cc in cols])
    val = np.concatenate([np.r_[du, dv] for du, dv in vals])
    base = 2 * npt
    prior_rows = base + np.arange(t)
    row = np.r_[row, prior_rows]
    col = np.r_[col, 4 + 2 * n + np.arange(t)]
    val = np.r_[val, prob.stature_slopes(logH)]
    if prob.n_face:
        row = np.r_[row, base + t + np.arange(prob.n_face)]
        col = np.r_[col, 4 + 2 * n + t + np.arange(prob.n_face)]
        val = np.r_[val, np.full(prob.n_face, 1.0 / face_sd)]
    if prob.n_lens:
        row = np.r_[row, base + t + prob.n_face]
        col = np.r_[col, prob._lens_col]
        val = np.r_[val, 1.0 / k1_prior_sd]
    m = base + t + prob.n_face + prob.n_lens
    ncol = 4 + 2 * n + t + prob.n_face + prob.n_lens
    return csr_matrix((val, (row, col)), shape=(m, ncol))
