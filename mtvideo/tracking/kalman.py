"""OC-SORT's 7-dim constant-velocity Kalman filter with observation-centric re-update (ORU).

State ``x = (u, v, s, r, u', v', s')``: box centre, area, aspect ratio ``w/h`` and the velocities
of the first three (the aspect ratio is constant). Observation ``z = (u, v, s, r)``. The matrices
are the official ones (SORT's, kept by OC-SORT and Deep OC-SORT):

* ``P0 = diag(10, 10, 10, 10, 1e4, 1e4, 1e4)`` (unobserved velocities get a large variance),
* ``Q = diag(1, 1, 1, 1, 0.01, 0.01, 1e-4)``,
* ``R = diag(1, 1, 10, 10)``.

The update uses the Joseph form ``P = (I-KH) P (I-KH)' + K R K'`` like filterpy. ``F`` and ``H``
only copy or add entries, so the products with them are written as slicing and additions; each
result is the same double (a sum of two terms rounds the same way in any order).

ORU, as the official code behaves: at the first frame a track is not matched, the filter saves
its state (the prior of that frame) and the last measurement. When the track is matched again
after ``k`` missed frames, the filter goes back to the saved state and replays ``k + 1`` virtual
observations interpolated linearly in ``(u, v, w, h)`` from the last measurement to the new one
(update, predict, update, ..., update), and then — as the official code does — applies the new
measurement once more as an ordinary update.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtvideo.tracking.boxes import box_to_z

DIM_X = 7
DIM_Z = 4

#: State transition: constant velocity for u, v, s; r constant.
F = np.eye(DIM_X)
F[0, 4] = F[1, 5] = F[2, 6] = 1.0
#: Measurement matrix: observe u, v, s, r.
H = np.eye(DIM_Z, DIM_X)
#: Initial covariance.
P0 = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])
#: Process noise.
Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 1e-4])
#: Measurement noise.
R = np.diag([1.0, 1.0, 10.0, 10.0])

_I = np.eye(DIM_X)


def predict_state(x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x = F x``, ``P = F P F' + Q`` (new arrays)."""
    x = x.copy()
    x[:3] += x[4:7]
    fp = P.copy()
    fp[:3, :] += P[4:7, :]
    fpf = fp.copy()
    fpf[:, :3] += fp[:, 4:7]
    return x, fpf + Q


def update_state(x: np.ndarray, P: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kalman update with observation ``z`` (Joseph form); returns new arrays."""
    y = z - x[:4]
    pht = P[:, :4]
    s = pht[:4, :] + R
    k = np.dot(pht, np.linalg.inv(s))
    x = x + np.dot(k, y)
    i_kh = _I.copy()
    i_kh[:, :4] -= k
    P = np.dot(np.dot(i_kh, P), i_kh.T) + np.dot(np.dot(k, R), k.T)
    return x, P


def similarity_transform(m: np.ndarray) -> np.ndarray:
    """The 7×7 linear map that a 2×2 image map ``m`` induces on the state.

    Centre and centre velocity are mapped by ``m``; area and area velocity scale by ``|det m|``;
    the aspect ratio is kept (exact for rotation-free similarities, which is what the camera
    motion estimate returns for small motions).
    """
    t = np.eye(DIM_X)
    t[0:2, 0:2] = m
    t[4:6, 4:6] = m
    area = abs(float(np.linalg.det(m)))
    t[2, 2] = t[6, 6] = area
    return t


@dataclass
class _Frozen:
    """What ORU needs from the first missed frame."""

    x: np.ndarray
    P: np.ndarray
    last_z: np.ndarray


class BoxKalmanFilter:
    """The filter of one track. ``x`` (7,) and ``P`` (7, 7) are float64 arrays.

    ``oru=False`` skips the replay (a found track gets an ordinary update), for ablations.
    """

    def __init__(self, box: np.ndarray, oru: bool = True) -> None:
        self.oru = oru
        self.x = np.zeros(DIM_X)
        self.x[:4] = box_to_z(box)
        self.P = P0.copy()
        # Whether the most recent update carried a measurement (False at birth, as officially:
        # the birth box is the initial state, not an update, so ORU needs a later measurement).
        self.observed = False
        self.last_z: np.ndarray | None = None
        self.missed = 0  # updates without a measurement since the last measurement
        self._frozen: _Frozen | None = None

    def predict(self, clamp_area: bool = True) -> None:
        """Advance one frame. With ``clamp_area`` a negative next area stops the area velocity."""
        if clamp_area and self.x[6] + self.x[2] <= 0:
            self.x[6] = 0.0
        self.x, self.P = predict_state(self.x, self.P)

    def update(self, z: np.ndarray | None) -> None:
        """Update with observation ``z`` (4,) or record a missed frame (``None``)."""
        if z is None:
            if self.observed and self.last_z is not None:
                self._frozen = _Frozen(self.x.copy(), self.P.copy(), self.last_z.copy())
            self.observed = False
            self.missed += 1
            return
        z = np.asarray(z, dtype=np.float64).reshape(DIM_Z)
        if self.oru and not self.observed and self._frozen is not None:
            self._replay(z)
        self.observed = True
        self.x, self.P = update_state(self.x, self.P, z)
        self.last_z = z.copy()
        self.missed = 0
        self._frozen = None

    def _replay(self, z: np.ndarray) -> None:
        frozen = self._frozen
        assert frozen is not None
        gap = self.missed + 1
        u1, v1, w1, h1 = _uvwh(frozen.last_z)
        u2, v2, w2, h2 = _uvwh(z)
        du, dv = (u2 - u1) / gap, (v2 - v1) / gap
        dw, dh = (w2 - w1) / gap, (h2 - h1) / gap
        x, P = frozen.x.copy(), frozen.P.copy()
        for i in range(gap):
            w = w1 + (i + 1) * dw
            h = h1 + (i + 1) * dh
            virtual = np.array([u1 + (i + 1) * du, v1 + (i + 1) * dv, w * h, w / h])
            x, P = update_state(x, P, virtual)
            if i != gap - 1:
                x, P = predict_state(x, P)
        self.x, self.P = x, P

    def warp(self, m: np.ndarray, t: np.ndarray) -> None:
        """Apply the image affine ``p -> m p + t`` to the state (and to the ORU snapshot)."""
        T = similarity_transform(m)
        self.x = T @ self.x
        self.x[:2] += t
        self.P = T @ self.P @ T.T
        if self.last_z is not None:
            self.last_z = _warp_z(self.last_z, m, t)
        if self._frozen is not None:
            f = self._frozen
            f.x = T @ f.x
            f.x[:2] += t
            f.P = T @ f.P @ T.T
            f.last_z = _warp_z(f.last_z, m, t)


def _uvwh(z: np.ndarray) -> tuple[float, float, float, float]:
    u, v, s, r = (float(c) for c in z[:4])
    return u, v, float(np.sqrt(s * r)), float(np.sqrt(s / r))


def _warp_z(z: np.ndarray, m: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = z.copy()
    out[:2] = m @ z[:2] + t
    out[2] = z[2] * abs(float(np.linalg.det(m)))
    return out
