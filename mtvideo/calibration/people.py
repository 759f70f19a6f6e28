"""The people-based fit: a scored search for the initial camera, then robust refinement.

1. **Score** of a candidate camera (focal length, pitch, roll; principal point at the image
   centre, square pixels): every upright person's head should lie on the line from their
   ankles to the camera's vertical vanishing point (sideways offset over a walking body's lean,
   ``_LEAN_SPREAD``), and equally tall people should come out equally tall (each person's
   stature relative to the camera height follows from their head and ankle rays; 6 % spread).
   Both terms are truncated quadratics, so sitting people and bad keypoints count at most a
   fixed amount. This is the horizon constraint (equally tall people's heads and feet meet on
   it) without forming pairs, and a level camera (vanishing point at infinity) is no special
   case.
2. **Initial camera** by a profile over the focal length: for each of 18 fields of view across
   ``_HFOV_SEARCH``, the best pitch and roll of a grid (2.5° and 2° steps) refined by
   Nelder-Mead; the best focal's camera then Nelder-Mead on all three, the focal kept within the
   searched range. The camera height puts the median relative stature at the stature prior.
3. **Refinement**: all head, shoulder, hip and ankle points of all observations reprojected,
   with the focal, pitch, roll and height, every observation's ground point and every person's
   stature free, the statures tied to the prior by a mixture (adults 1.70 ± 0.09 m and a broad
   component: children and odd tracks barely pull, :mod:`mtvideo.calibration.stature_prior`),
   residuals in units of each point's expected spread and a soft-L1 loss on the points
   (sitting, bending, cyclists, children and bad keypoints are outliers). The final pass moves
   each walker's head, shoulders and ankles along their walking direction (``PART_OFFSETS``),
   and gives each person who stands a facing direction of their own (``FACE_SD``): their head
   sits in front of the body axis the same way in every frame, which unmodelled turns the
   verticals of a crowd with a few people standing.
   Both passes fit the lens's radial distortion too (``FIT_LENS``, one coefficient with a prior
   on a pinhole; with ``LENS_BIC`` the final pass is refitted as a pinhole and the lens kept
   only where BIC prefers it): the principal point stays at the image centre. Both run to
   convergence (:mod:`mtvideo.calibration.sparse_lm`), so the answer does not depend on where a
   capped solver happened to stop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from scipy.optimize import minimize
from scipy.sparse import csr_matrix, vstack

from mtvideo.calibration import sparse_lm, stature_prior
from mtvideo.calibration.geometry import rotations
from mtvideo.calibration.linearized import person_influence
from mtvideo.calibration.motion import steady_walking
from mtvideo.calibration.observations import ANKLES, HEAD, Observations
from mtvideo.calibration.people_jacobian import MIN_DEPTH_M, jacobian
from mtvideo.camera import meet_plane, normalized, radial_distort, to_pixels

#: Relative sideways spread of a person's head-to-ankle line about the true vertical (walking).
_LEAN_SPREAD = 0.05
#: Focal lengths searched, as horizontal fields of view (degrees).
_HFOV_SEARCH = (10.0, 150.0)
#: Observations scored on the initial camera's grid (an evenly spread sample).
_GRID_OBSERVATIONS = 300


@dataclass(frozen=True)
class Fit:
    """A fitted camera (principal point at the image centre) and its nuisance parameters."""

    focal_px: float
    pitch_rad: float
    roll_rad: float
    height_m: float
    ground: np.ndarray  # (N, 2) each observation's ground point, self frame
    stature: np.ndarray  # (n_tracks,) metres
    inlier: np.ndarray  # (N,) bool: observation agrees with the fit
    rms_px: float  # RMS reprojection error of the inliers' points
    k1: float = 0.0  # the lens's radial distortion (OpenCV's first coefficient)
    #: (n_units, 5) each bootstrap unit's (each person's, then each scene line's) linearised
    #: influence on [log f, pitch, roll, log h, k1] (see :mod:`mtvideo.calibration.linearized`),
    #: or None when not asked for
    influence: np.ndarray | None = None
    #: evaluations of each refinement pass, and whether every pass converged (a pass that
    #: reaches ``sparse_lm.MAX_STEPS`` crawls along a valley the people do not pin down)
    solver_steps: tuple[int, ...] = ()
    converged: bool = True
    #: the final pass's robust cost and its number of image residuals (two per point)
    cost: float = math.nan
    n_residuals: int = 0

    @property
    def x0(self) -> np.ndarray:
        g = [math.log(self.focal_px), self.pitch_rad, self.roll_rad, math.log(self.height_m)]
        return np.concatenate([g, self.ground[:, 0], self.ground[:, 1], np.log(self.stature)])


def _verticality(
    obs: Observations, image_size: tuple[int, int], focal: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Sideways offset of each head from the line through its ankles and the vertical vanishing
    point, over the tolerance of a walking body: (C, N) for C candidate cameras (focal (C,),
    R (C, 3, 3))."""
    w, h = image_size
    down = -R[:, 2, :]  # world down in camera coordinates (rows of R are world axes)
    V = np.c_[
        down[:, 0] * focal + w / 2 * down[:, 2], down[:, 1] * focal + h / 2 * down[:, 2], down[:, 2]
    ]
    foot, head = obs.foot, obs.head
    d = head - foot
    length = np.linalg.norm(d, axis=1)
    t = V[:, None, :2] - V[:, None, 2:3] * foot[None]
    cross = d[:, 0] * t[..., 1] - d[:, 1] * t[..., 0]
    sine = cross / np.maximum(length * np.linalg.norm(t, axis=-1), 1e-12)
    tol = _LEAN_SPREAD * length + np.hypot(obs.sigma[:, HEAD], obs.sigma[:, ANKLES]) * 0.5
    return sine * length / tol


def relative_statures(
    obs: Observations, image_size: tuple[int, int], focal: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Each observation's stature over the camera height for C candidate cameras: (C, N), NaN
    where the rays do not meet a person standing in front of the camera."""
    w, h = image_size

    def slope(uv: np.ndarray) -> np.ndarray:
        # world ray of each pixel, R @ [x, y, 1], by broadcasting (a batched einsum is slower)
        x = (uv[:, 0] - w / 2)[None] / focal[:, None]
        y = (uv[:, 1] - h / 2)[None] / focal[:, None]
        wx, wy, wz = (
            R[:, k, 0, None] * x + R[:, k, 1, None] * y + R[:, k, 2, None] for k in range(3)
        )
        return wz / np.maximum(np.hypot(wx, wy), 1e-12)

    a, b = slope(obs.foot), slope(obs.head)
    ra, rh = obs.ratio[:, ANKLES], obs.ratio[:, HEAD]
    with np.errstate(divide="ignore", invalid="ignore"):
        stature = (b - a) / (b * ra - a * rh)
        dist = (ra * stature - 1.0) / a
    return np.where((stature > 0) & (dist > 0) & np.isfinite(stature), stature, np.nan)


def _row_medians(a: np.ndarray) -> np.ndarray:
    """Median of each row's finite values (NaN for a row without any), by one sort: NumPy's
    ``nanmedian`` loops over small rows and was half the cost of the focal search."""
    finite = np.isfinite(a)
    k = finite.sum(axis=1)
    v = np.sort(np.where(finite, a, np.inf), axis=1)
    lo, hi = np.maximum(k - 1, 0) // 2, np.maximum(k, 1) // 2
    rows = np.arange(len(a))
    with np.errstate(invalid="ignore"):
        med = 0.5 * (v[rows, lo] + v[rows, hi])
    return np.where(k > 0, med, np.nan)


def _grid_scores(obs: Observations, image_size: tuple[int, int], focal, pitch, roll) -> np.ndarray:
    """Truncated-quadratic score of candidate cameras: heads off the vertical through the
    ankles, and statures that disagree (equally tall people; 6 % spread)."""
    focal, pitch, roll = (np.asarray(a, dtype=np.float64).ravel() for a in (focal, pitch, roll))
    R = rotations(pitch, roll)
    vert = np.minimum(_verticality(obs, image_size, focal, R) ** 2, 9.0)
    rel = relative_statures(obs, image_size, focal, R)
    log_rel = np.log(rel)
    med = _row_medians(log_rel)[:, None]
    dev = np.where(np.isfinite(log_rel), ((log_rel - med) / 0.06) ** 2, 9.0)
    return vert.mean(axis=1) + np.minimum(dev, 9.0).mean(axis=1)


def _tilt_at_focal(
    obs: Observations, image_size: tuple[int, int], focal: float, start: np.ndarray
) -> tuple[float, np.ndarray]:
    """(score, [pitch, roll]) of the best tilt at one focal length (Nelder-Mead from ``start``):
    one point of the focal length's profile."""
    sol = minimize(
        lambda x: float(_grid_scores(obs, image_size, focal, x[0], x[1])[0]),
        start,
        method="Nelder-Mead",
        options={
            "xatol": 1e-3,
            "fatol": 1e-4,
            "initial_simplex": np.vstack([start, start + np.diag([0.03, 0.03])]),
        },
    )
    return float(sol.fun), np.asarray(sol.x)


def initial_camera(
    obs: Observations, image_size: tuple[int, int], stature_m: float
) -> tuple[float, float, float, float]:
    """(focal, pitch, roll, height): the focal length whose best tilt scores best (a profile
    over the grid's focal lengths, each tilt refined from the grid's best, since the grid's
    2.5° steps of pitch are coarser than the valley of focal against pitch), then Nelder-Mead
    on all three; the height puts the median stature at the prior."""
    w = image_size[0]
    if len(obs) > 1500:  # the score is an average: a spread sample is as good
        obs = obs.subset(np.linspace(0, len(obs) - 1, 1500).astype(int))
    # the grid only has to find the basin: a smaller spread sample finds it
    grid_obs = obs
    if len(obs) > _GRID_OBSERVATIONS:
        grid_obs = obs.subset(np.linspace(0, len(obs) - 1, _GRID_OBSERVATIONS).astype(int))
    hfov = np.geomspace(*_HFOV_SEARCH, 18)
    focal = w / 2 / np.tan(np.radians(hfov) / 2)
    pitch = np.radians(np.arange(-10.0, 50.1, 2.5))
    roll = np.radians(np.arange(-12.0, 12.1, 2.0))
    P, Rr = (a.ravel() for a in np.meshgrid(pitch, roll, indexing="ij"))
    profile = []
    for fk in focal:
        scores = _grid_scores(grid_obs, image_size, np.full(len(P), fk), P, Rr)
        best = int(np.argmin(scores))
        profile.append(_tilt_at_focal(grid_obs, image_size, fk, np.array([P[best], Rr[best]])))
    k = int(np.argmin([score for score, _ in profile]))
    start = np.r_[math.log(focal[k]), profile[k][1]]
    sol = minimize(
        lambda x: float(_grid_scores(obs, image_size, math.exp(x[0]), x[1], x[2])[0]),
        start,
        method="Nelder-Mead",
        options={
            "xatol": 1e-4,
            "fatol": 1e-6,
            "initial_simplex": np.vstack([start, start + np.diag([0.1, 0.03, 0.03])]),
        },
    )
    # within the searched fields of view: beyond them the people do not determine the focal
    # length, and a camera far outside (a 5° lens) would put every person out of reach
    f = float(np.clip(math.exp(sol.x[0]), focal.min(), focal.max()))
    pitch0, roll0 = float(sol.x[1]), float(sol.x[2])
    rel = relative_statures(obs, image_size, np.array([f]), rotations(pitch0, roll0)[None])[0]
    height = stature_m / float(np.nanmedian(rel)) if np.isfinite(rel).any() else 3.0
    return f, pitch0, roll0, height


def _initial_ground(
    obs: Observations,
    image_size: tuple[int, int],
    f: float,
    pitch: float,
    roll: float,
    h: float,
    stature_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Ground points (N, 2) from the ankle rays, and which observations have one."""
    w, hh = image_size
    R = rotations(pitch, roll)
    uv = obs.foot
    ray = np.c_[(uv[:, 0] - w / 2) / f, (uv[:, 1] - hh / 2) / f, np.ones(len(uv))] @ R.T
    z_foot = obs.ratio[:, ANKLES] * stature_m
    ground, ok = meet_plane(np.array([0.0, 0.0, h]), ray, z_foot)
    ground = np.where(ok[:, None], ground, 0.0)
    ok &= np.linalg.norm(ground, axis=1) < 500.0
    return ground, ok


#: Forward offset of each part from the point below the pelvis, in statures, as ``a + b·speed``
#: (m/s): the face sits in front of the neck and leans with the walk, the swinging ankle trails
#: (simulator means, ``benchmarks/calibration.py --ratios``).
PART_OFFSETS = ((0.043, 0.015), (0.010, 0.011), (0.0, 0.0), (-0.019, -0.038))
#: Residual (in expected spreads) beyond which the soft-L1 loss grows linearly.
_FSCALE = 1.5
#: Loss of the final refinement (the first pass is soft-L1 from the initial camera).
FINAL_LOSS = "soft_l1"
#: Whether the final refinement gives each person who stands a facing direction of their own.
USE_FACING = True
#: Prior spread (statures, per horizontal component) of a standing person's head offset: the
#: standing offset of the head (``PART_OFFSETS``) along a direction nobody knows.
FACE_SD = PART_OFFSETS[0][0]
#: Whether the refinement fits the lens's radial distortion (one coefficient, OpenCV's ``k1``):
#: a barrel lens pulls the people near the edges inwards and shortens them, which a pinhole fit
#: reads as a wrong focal length and tilt. The prior is centred on a pinhole with the spread of
#: ordinary lenses (wide surveillance lenses reach ``k1`` −0.3).
FIT_LENS = True
K1_PRIOR_SD = 0.1
#: Whether the lens is kept only where it pays for itself: the final pass is fitted again as a
#: pinhole, and the lens kept when BIC prefers it (:func:`lens_pays`).
LENS_BIC = False
#: Largest k1 fitted: ordinary lenses are barrel (k1 < 0) or nearly pinhole; what a positive k1
#: would absorb on the simulator's pinholes is model error, not a lens.
K1_MAX = 0.0
#: The fitted lens stays monotonic out to the image corners: ``1 + 3·k1·r²`` above this there.
_LENS_MONOTONIC = 0.25
#: Whether :func:`fit_people` adds the steady-walking cue by default
#: (:mod:`mtvideo.calibration.motion`): people walk at a nearly constant speed.
USE_MOTION = False
#: Below this speed (m/s) the walking direction is unknown and no offset is modelled.
_MIN_SPEED = 0.3


def walking_motion(obs: Observations, ground: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heading (N, 2) unit vectors and speed (N,) m/s of each observation, from its track's
    ground points (central differences over neighbours less than 2 s apart; 0 when unknown)."""
    heading = np.zeros((len(obs), 2))
    speed = np.zeros(len(obs))
    for t in range(obs.n_tracks):
        idx = np.flatnonzero(obs.track == t)
        if len(idx) < 2:
            continue
        idx = idx[np.argsort(obs.time_s[idx])]
        ts, xy = obs.time_s[idx], ground[idx]
        for k, i in enumerate(idx):
            a, b = max(k - 1, 0), min(k + 1, len(idx) - 1)
            dt = ts[b] - ts[a]
            if dt <= 0 or dt > 2.0:
                continue
            v = (xy[b] - xy[a]) / dt
            sp = float(np.linalg.norm(v))
            if sp >= _MIN_SPEED:
                heading[i] = v / sp
                speed[i] = min(sp, 1.8)
    return heading, speed


class Block(Protocol):
    """More evidence on the camera than the people's points: extra residual rows of the
    refinement (scene lines, the people's walking motion), each in units of its expected
    spread, over the refinement's parameters ``x`` (no parameters of its own)."""

    #: bootstrap units of its own (a line segment), beside the people
    n_units: int

    def residuals(self, prob: _Problem, x: np.ndarray) -> np.ndarray:
        """(m,) the block's residuals at ``x``."""
        ...

    def jacobian(self, prob: _Problem, x: np.ndarray) -> csr_matrix:
        """(m, len(x)) their derivatives."""
        ...

    def clusters(self, prob: _Problem, first_unit: int) -> np.ndarray:
        """(m,) the bootstrap unit of each row: a person (track id), one of the block's own
        units (``first_unit`` + k), or -1 (a prior of no unit)."""
        ...


#: Builds a block for one refinement problem (its observations, image size and layout).
Cue = Callable[["_Problem"], Block]


class _Problem:
    """The refinement's residuals over x = [log f, pitch, roll, log h, X (N), Y (N), log H (T)]
    and, with ``facing``, each person's standing head offset [(T, 2) statures]."""

    def __init__(
        self,
        obs: Observations,
        image_size: tuple[int, int],
        stature_m: float,
        stature_sd: float,
        heading: np.ndarray | None = None,
        speed: np.ndarray | None = None,
        facing: bool = False,
        lens: bool | None = None,
        cues: Sequence[Cue] = (),
        x_start: np.ndarray | None = None,
        k1_start: float = 0.0,
    ) -> None:
        self.n, self.t = len(obs), obs.n_tracks
        # where the solver starts (a cue may choose its evidence by that camera)
        self.x_start, self.k1_start = x_start, k1_start
        self.obs, self.image_size = obs, image_size
        self.n_face = 2 * self.t if facing else 0
        self.cx, self.cy = image_size[0] / 2, image_size[1] / 2
        self.obs_i, self.part = np.nonzero(obs.mask)
        self.uv = obs.uv[self.obs_i, self.part]
        self.sigma = obs.sigma[self.obs_i, self.part]
        self.ratio = obs.ratio[self.obs_i, self.part]
        self.track = obs.track[self.obs_i]
        self.log_prior = math.log(stature_m)
        self.log_sd = stature_sd / stature_m
        # the stature rows: the mixture's are negative log-likelihoods, fitted without the loss
        self.mixture = stature_prior.FORM in ("mixture", "mixture-soft-l1")
        plain = stature_prior.FORM == "mixture"
        self.plain_rows = 2 * len(self.obs_i) + np.arange(self.t if plain else 0)
        offsets = np.asarray(PART_OFFSETS)
        if heading is None or speed is None:
            heading, speed = np.zeros((self.n, 2)), np.zeros(self.n)
        sp = speed[self.obs_i]
        off = (offsets[self.part, 0] + offsets[self.part, 1] * sp) * (sp > 0)
        self.offset = off[:, None] * heading[self.obs_i]
        # a person who stands faces a way of their own: the standing offsets (``a``) along an
        # unknown direction, one per person (``facing``)
        self.face_gain = offsets[self.part, 0] / offsets[HEAD, 0] * (sp <= 0)
        self.n_lens = 1 if (FIT_LENS if lens is None else lens) else 0
        # normalised radius² of the image corner at focal f is r2_corner_px / f²
        self.r2_corner_px = self.cx**2 + self.cy**2
        self.blocks = tuple(cue(self) for cue in cues)  # last: a cue may read the layout

    def unpack(self, x: np.ndarray):
        n, t = self.n, self.t
        return x[:4], x[4 : 4 + n], x[4 + n : 4 + 2 * n], x[4 + 2 * n : 4 + 2 * n + t]

    @property
    def _lens_col(self) -> int:
        return 4 + 2 * self.n + self.t + self.n_face

    def k1(self, x: np.ndarray) -> float:
        """The lens's radial distortion (0 without a lens)."""
        return float(x[self._lens_col]) if self.n_lens else 0.0

    def bounds(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Free parameters, except the lens: barrel or none (``K1_MAX``), and not folding back
        before the image corner (at the starting focal length)."""
        lo, hi = np.full(len(x0), -np.inf), np.full(len(x0), np.inf)
        if self.n_lens:
            r2 = self.r2_corner_px / math.exp(2 * x0[0])
            lo[self._lens_col] = -(1 - _LENS_MONOTONIC) / (3 * r2)
            hi[self._lens_col] = K1_MAX
        return lo, hi

    def face(self, x: np.ndarray) -> np.ndarray:
        """(T, 2) each person's standing head offset, statures (zeros without ``facing``)."""
        if not self.n_face:
            return np.zeros((self.t, 2))
        start = 4 + 2 * self.n + self.t
        return x[start : start + self.n_face].reshape(self.t, 2)

    def project(self, x: np.ndarray) -> np.ndarray:
        g, X, Y, logH = self.unpack(x)
        f, pitch, roll, h = math.exp(g[0]), g[1], g[2], math.exp(g[3])
        R = rotations(pitch, roll)
        H = np.exp(logH[self.track])
        P = np.c_[X[self.obs_i], Y[self.obs_i], self.ratio * H - h]
        offset = self.offset
        if self.n_face:
            offset = offset + self.face_gain[:, None] * self.face(x)[self.track]
        P[:, :2] += offset * H[:, None]
        xn, yn = normalized(P @ R, MIN_DEPTH_M)
        if self.n_lens:
            xn, yn = radial_distort(xn, yn, self.k1(x))
        return to_pixels(xn, yn, np.array([[f, 0.0, self.cx], [0.0, f, self.cy], [0.0, 0.0, 1.0]]))

    def residuals(self, x: np.ndarray) -> np.ndarray:
        r = (self.project(x) - self.uv) / self.sigma[:, None]
        prior = self.stature_rows(self.unpack(x)[3])
        face = self.face(x).ravel()[: self.n_face] / FACE_SD
        lens = np.array([self.k1(x) / K1_PRIOR_SD])[: self.n_lens]
        extra = [b.residuals(self, x) for b in self.blocks]
        return np.concatenate([r.ravel(), prior, face, lens, *extra])

    def stature_rows(self, log_h: np.ndarray) -> np.ndarray:
        """(T,) the statures' prior rows: the mixture (:mod:`stature_prior`) or a Gaussian."""
        d = log_h - self.log_prior
        return stature_prior.residual(d, self.log_sd) if self.mixture else d / self.log_sd

    def stature_slopes(self, log_h: np.ndarray) -> np.ndarray:
        """(T,) d stature row / d log H."""
        d = log_h - self.log_prior
        if self.mixture:
            return stature_prior.derivative(d, self.log_sd)
        return np.full(len(d), 1.0 / self.log_sd)

    def jacobian(self, x: np.ndarray) -> csr_matrix:
        """d residuals / d x: the people's rows analytic, then each block's."""
        j = jacobian(self, x, FACE_SD, K1_PRIOR_SD)
        if not self.blocks:
            return j
        return csr_matrix(vstack([j, *(b.jacobian(self, x) for b in self.blocks)]))

    @property
    def n_units(self) -> int:
        """Bootstrap units: the people, then the blocks' own."""
        return self.t + sum(b.n_units for b in self.blocks)

    def block_clusters(self) -> np.ndarray:
        """The bootstrap unit of each block row (after the people's rows)."""
        out, first = [], self.t
        for b in self.blocks:
            out.append(np.asarray(b.clusters(self, first), np.int64))
            first += b.n_units
        return np.concatenate(out) if out else np.zeros(0, np.int64)

    def x_extra(self, k1: float = 0.0) -> np.ndarray:
        """Starting values of the facing parameters (facing the camera's way: no offset) and
        of the lens."""
        return np.r_[np.zeros(self.n_face), np.full(self.n_lens, k1)]


def refine(
    obs: Observations,
    image_size: tuple[int, int],
    x0: np.ndarray,
    stature_m: float,
    stature_sd: float,
    motion: tuple[np.ndarray, np.ndarray] | None = None,
    loss: str = "soft_l1",
    facing: bool = False,
    k1: float = 0.0,
    influence: bool = False,
    lens: bool | None = None,
    cues: Sequence[Cue] = (),
) -> Fit:
    """Robust bundle adjustment of the camera, ground points and statures (see the module);
    ``motion`` (heading, speed) of each observation adds the walking offsets of the parts,
    ``facing`` a standing head offset of each person (for the observations without motion);
    ``k1`` starts the lens; ``influence`` adds each person's linearised influence on the camera
    (:func:`mtvideo.calibration.linearized.person_influence`); ``lens`` fits the lens (default
    ``FIT_LENS``); ``cues`` add evidence beyond the people's points (:class:`Block`)."""
    heading, speed = motion if motion is not None else (None, None)
    prob = _Problem(
        obs, image_size, stature_m, stature_sd, heading, speed, facing, lens, cues, x0, k1
    )
    start = np.r_[x0, prob.x_extra(k1)]
    lo, hi = prob.bounds(start)
    start = np.clip(start, lo + 1e-6, hi - 1e-6)  # a lens started beyond this focal's fold
    sol = sparse_lm.solve(
        prob.residuals,
        prob.jacobian,
        start,
        (lo, hi),
        loss=loss,
        f_scale=_FSCALE,
        plain=prob.plain_rows,
    )
    g, X, Y, logH = prob.unpack(sol.x)
    err = prob.project(sol.x) - prob.uv
    norm = np.linalg.norm(err, axis=1) / prob.sigma
    bad = np.zeros(len(obs))
    np.add.at(bad, prob.obs_i, norm > 3.0)
    inlier = bad == 0
    pts = inlier[prob.obs_i]
    rms = float(np.sqrt(np.mean(np.sum(err[pts] ** 2, axis=1)))) if pts.any() else math.nan
    return Fit(
        focal_px=math.exp(g[0]),
        pitch_rad=float(g[1]),
        roll_rad=float(g[2]),
        height_m=math.exp(g[3]),
        ground=np.c_[X, Y],
        stature=np.exp(logH),
        inlier=inlier,
        rms_px=rms,
        k1=prob.k1(sol.x),
        influence=_influence(prob, sol, loss) if influence else None,
        solver_steps=(sol.nfev,),
        converged=sol.converged,
        cost=sol.cost,
        n_residuals=prob.uv.size,
    )


def lens_pays(lens: Fit, pinhole: Fit) -> bool:
    """Whether the lens's one parameter pays for itself by BIC with the residuals' scale
    unknown: ``n·ln(cost_pinhole / cost_lens) > ln n``, the robust costs standing in for the
    sums of squares (model error, not the keypoints' noise, sets their scale)."""
    n = lens.n_residuals
    if not (n > 1 and lens.cost > 0 and pinhole.cost > 0):
        return False
    return n * math.log(pinhole.cost / lens.cost) > math.log(n)


def _influence(prob: _Problem, sol, loss: str) -> np.ndarray:
    """(U, 5) each bootstrap unit's influence on [log f, pitch, roll, log h, k1]: the people,
    then the blocks' own units (k1's column is 0 without the lens)."""
    cluster = np.r_[
        np.repeat(prob.track, 2),
        np.arange(prob.t),
        np.repeat(np.arange(prob.t), 2)[: prob.n_face],
        np.full(prob.n_lens, -1),
        prob.block_clusters(),
    ]
    columns = np.r_[0:4, [prob._lens_col] * prob.n_lens].astype(int)
    inf = person_influence(
        sol.jac, sol.fun, cluster, prob.n_units, columns, loss, _FSCALE, prob.plain_rows
    )
    return inf if prob.n_lens else np.c_[inf, np.zeros(len(inf))]


def _tukey_location(dev: np.ndarray, scale: float) -> float:
    m = float(np.median(dev))
    for _ in range(20):
        z = (dev - m) / scale
        w = np.where(np.abs(z) < 1, (1 - z**2) ** 2, 0.0)
        if w.sum() <= 0:
            break
        m_new = float(np.sum(w * dev) / w.sum())
        if abs(m_new - m) < 1e-7:
            return m_new
        m = m_new
    return m


def rescale_to_prior(fit: Fit, stature_m: float, stature_sd: float, c: float = 4.0) -> Fit:
    """The scene scaled so that the adults' statures centre on the prior: a Tukey-biweight
    location of the log statures (children, sitting people and bad tracks beyond ``c`` prior
    spreads get no weight). Scale is a pure gauge of the reprojection problem, so only the
    prior sets it, and a plain least-squares prior would let 15 % children raise the camera by
    5–8 % (simulator)."""
    dev = np.log(fit.stature) - math.log(stature_m)
    k = math.exp(-_tukey_location(dev, c * stature_sd / stature_m))
    return replace(fit, height_m=fit.height_m * k, ground=fit.ground * k, stature=fit.stature * k)


def fit_people(
    obs: Observations,
    image_size: tuple[int, int],
    stature_m: float,
    stature_sd: float,
    rng: np.random.Generator,
    cues: Sequence[Cue] | None = None,
) -> tuple[Fit | None, Observations, tuple[np.ndarray, np.ndarray] | None]:
    """Initial camera, a first refinement, the walking motion from its ground points, and the
    final refinement with the walking offsets; returns the fit, the observations it used and
    their motion (heading, speed); no fit when too few people stand on the initial ground.
    ``cues`` add their evidence to every refinement (:class:`Block`); by default
    :func:`default_cues`."""
    del rng  # the initial grid is deterministic
    cues = default_cues() if cues is None else cues
    f, pitch, roll, h = initial_camera(obs, image_size, stature_m)
    ground, ok = _initial_ground(obs, image_size, f, pitch, roll, h, stature_m)
    obs = obs.subset(ok)
    ground = ground[ok]
    if len(obs) < 10 or obs.n_tracks < 2:
        return None, obs, None
    x0 = np.concatenate(
        [
            [math.log(f), pitch, roll, math.log(h)],
            ground[:, 0],
            ground[:, 1],
            np.full(obs.n_tracks, math.log(stature_m)),
        ]
    )
    first = refine(obs, image_size, x0, stature_m, stature_sd, cues=cues)
    motion = walking_motion(obs, first.ground)
    fit = refine(
        obs,
        image_size,
        first.x0,
        stature_m,
        stature_sd,
        motion,
        loss=FINAL_LOSS,
        facing=USE_FACING,
        k1=first.k1,
        influence=True,
        cues=cues,
    )
    steps, converged = first.solver_steps + fit.solver_steps, first.converged and fit.converged
    if FIT_LENS and LENS_BIC:
        pinhole = refine(obs, image_size, first.x0, stature_m, stature_sd, motion,
                         FINAL_LOSS, USE_FACING, influence=True, lens=False, cues=cues)  # fmt: skip
        steps, converged = steps + pinhole.solver_steps, converged and pinhole.converged
        fit = fit if lens_pays(fit, pinhole) else pinhole
    fit = replace(fit, solver_steps=steps, converged=converged)
    return rescale_to_prior(fit, stature_m, stature_sd), obs, motion


def default_cues() -> tuple[Cue, ...]:
    """The cues :func:`fit_people` uses unless told: steady walking with ``USE_MOTION``."""
    return (steady_walking,) if USE_MOTION else ()
