"""The scene's vertical edges as evidence on the camera: walls, poles, doors and window frames.

A static camera sees the same building edges in every frame, and a vertical edge points at the
vertical vanishing point far more precisely than a walking body does: a body leans and swings by
a few degrees, an edge by a few tenths. The edges come from the line-segment detector on the
median of a few frames (people move, the scene stays), and enter the people refinement as one
residual per segment (:class:`VerticalLines`): its endpoint's distance from the line through its
midpoint and the vanishing point, undistorted by the lens being fitted, over the spread of an
edge. Which segments are vertical is decided by the camera the refinement starts from (within
:data:`GATE_DEG`), so a tilted wall, a tripod leg or a lamp's arm stays out, and each segment is a
bootstrap unit of its own.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix

from mtvideo.calibration.geometry import rotations

#: Shortest segment used, as a share of the image diagonal (LSD breaks long edges into pieces;
#: shorter ones point too loosely).
MIN_LENGTH_FRAC = 0.03
#: A segment counts as vertical when it is within this many degrees of the vertical that the
#: starting camera predicts at its midpoint.
GATE_DEG = 3.0
#: Fewest segments within the gate, spread over at least :data:`MIN_SPREAD` of the image width,
#: for the vertical edges to count: a scene without buildings still has a few near-vertical
#: segments (a receding kerb, a leaning branch), which agree on nothing.
MIN_VERTICALS = 8
MIN_SPREAD = 0.2
#: Spread of a vertical edge's direction (degrees): real edges are not exactly plumb, and the
#: detector's pieces of an edge wobble.
EDGE_SD_DEG = 0.3
#: Residual (in spreads) at which a vertical segment's pull levels off: ``C·tanh(z / C)``. A
#: receding kerb or a leaning pole can pass the gate, and must not outweigh the true edges.
SATURATION = 3.0
#: Endpoint noise of the detector (pixels).
ENDPOINT_SD_PX = 0.3
#: Frames, spread over the clip, whose median the detector reads: the people who walk leave it,
#: a few frames suffice, and each costs a grey copy held until the fit.
BACKGROUND_FRAMES = 7
#: Most segments kept (the longest): enough to pin the vanishing point, bounded in cost.
MAX_SEGMENTS = 400


def background(frames: list[np.ndarray]) -> np.ndarray:
    """The per-pixel median of a few grey frames (uint8): the scene without the people who
    walk through it."""
    stack = np.stack([np.asarray(f, np.uint8) for f in frames])
    return np.median(stack, axis=0).astype(np.uint8)


def detect_segments(gray: np.ndarray) -> np.ndarray:
    """Straight segments (M, 4) ``u1, v1, u2, v2`` of a grey image (OpenCV's line-segment
    detector), at least :data:`MIN_LENGTH_FRAC` of the diagonal long, the longest
    :data:`MAX_SEGMENTS`."""
    import cv2

    lsd = cv2.createLineSegmentDetector()
    found = lsd.detect(np.ascontiguousarray(gray))[0]
    if found is None:
        return np.zeros((0, 4))
    seg = found.reshape(-1, 4).astype(np.float64)
    length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    keep = length >= MIN_LENGTH_FRAC * math.hypot(*gray.shape[:2])
    seg, length = seg[keep], length[keep]
    return seg[np.argsort(-length)[:MAX_SEGMENTS]]


def undistort(xd: np.ndarray, yd: np.ndarray, k1: float) -> tuple[np.ndarray, np.ndarray]:
    """Normalized coordinates before the radial lens ``(1 + k1 r²)``: the undistorted radius
    solves ``r (1 + k1 r²) = r_d``, by Newton's method from ``r_d``, which approaches the root
    from one side (the cubic is concave for a barrel lens, convex otherwise). A barrel lens folds
    back beyond ``r² = -1/(3 k1)``; a point past its fold maps to the fold."""
    rd = np.hypot(xd, yd)
    r = rd.copy()
    k1 = np.asarray(k1, np.float64)  # a number, or one per row of a batch (P, 1)
    fold = np.where(k1 < 0, np.sqrt(-1.0 / (3.0 * np.minimum(k1, -1e-300))), np.inf)
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(8):
            slope = np.maximum(1.0 + 3.0 * k1 * r * r, 1e-6)
            r = np.minimum(r - (r * (1.0 + k1 * r * r) - rd) / slope, fold)
    scale = np.where(rd > 0, r / np.maximum(rd, 1e-300), 1.0)
    return xd * scale, yd * scale


def vertical_offsets(
    seg: np.ndarray, image_size: tuple[int, int], focal: float, pitch: float, roll: float, k1: float
) -> tuple[np.ndarray, np.ndarray]:
    """Each segment's first endpoint's distance (undistorted pixels) from the line through its
    midpoint and the vertical vanishing point of the camera, and the segment's length (pixels)."""
    up = rotations(pitch, roll)[2]  # world up in camera coordinates: the vanishing point
    dist, length = batch_offsets(seg, image_size, np.array([focal]), up[None], np.array([k1]))
    return dist[0], length[0]


def batch_offsets(
    seg: np.ndarray, image_size: tuple[int, int], focal: np.ndarray, up: np.ndarray, k1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`vertical_offsets` for P cameras at once (focal (P,), up (P, 3): the world's up in
    each camera's coordinates, k1 (P,)): (P, K) offsets and lengths. One call for all the
    perturbed cameras of a numerical Jacobian, where the segments are too few to amortise
    NumPy's per-call cost."""
    cx, cy = image_size[0] / 2, image_size[1] / 2
    f, k = focal[:, None], k1[:, None]
    ends = []
    for a in (0, 2):
        ends.append(undistort((seg[None, :, a] - cx) / f, (seg[None, :, a + 1] - cy) / f, k))
    (x1, y1), (x2, y2) = ends
    ux, uy, uz = up[:, 0, None], up[:, 1, None], up[:, 2, None]
    mx, my = (x1 + x2) / 2, (y1 + y2) / 2
    # the line through (mx, my, 1) and the vanishing point, and the endpoint's distance from it
    lx, ly = my * uz - uy, ux - mx * uz
    lz = mx * uy - my * ux
    dist = (lx * x1 + ly * y1 + lz) / np.maximum(np.hypot(lx, ly), 1e-300)
    return dist * f, f * np.hypot(x2 - x1, y2 - y1)


def select_vertical(
    seg: np.ndarray, image_size: tuple[int, int], focal: float, pitch: float, roll: float, k1: float
) -> np.ndarray:
    """The segments within :data:`GATE_DEG` of the camera's vertical (a bool mask)."""
    if not len(seg):
        return np.zeros(0, bool)
    off, length = vertical_offsets(seg, image_size, focal, pitch, roll, k1)
    angle = np.degrees(np.arcsin(np.clip(2 * np.abs(off) / np.maximum(length, 1e-9), 0, 1)))
    return angle <= GATE_DEG


def vertical_edges(
    seg: np.ndarray, image_size: tuple[int, int], focal: float, pitch: float, roll: float, k1: float
) -> np.ndarray:
    """The segments (K, 4) the camera takes as vertical (:func:`select_vertical`), or none when
    fewer than :data:`MIN_VERTICALS` of them spread over :data:`MIN_SPREAD` of the width."""
    seg = np.asarray(seg, np.float64).reshape(-1, 4)
    chosen = seg[select_vertical(seg, image_size, focal, pitch, roll, k1)]
    u = (chosen[:, 0] + chosen[:, 2]) / 2
    if len(u) < MIN_VERTICALS or np.ptp(u) < MIN_SPREAD * image_size[0]:
        return chosen[:0]
    return chosen


class Backdrop:
    """Grey copies of :data:`BACKGROUND_FRAMES` frames spread over a clip of about ``expected``
    frames (offered in order, numbered from 0), and the segments of their median."""

    def __init__(self, expected: int, frames: int = BACKGROUND_FRAMES) -> None:
        self.every = max(1, expected // frames)
        self.frames = frames
        self.greys: list[np.ndarray] = []

    @property
    def full(self) -> bool:
        return len(self.greys) >= self.frames

    def offer(self, k: int, image_rgb: np.ndarray) -> None:
        """Keep the ``k``-th frame's grey copy if it is one of the spread ones."""
        if k % self.every == 0 and not self.full:
            import cv2

            self.greys.append(cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY))

    def segments(self) -> np.ndarray | None:
        """The detected segments of the kept frames' median (None without frames)."""
        return detect_segments(background(self.greys)) if self.greys else None


def central_differences(fun, x: np.ndarray, columns: list[int]) -> csr_matrix:
    """The Jacobian (m, len(x)) of ``fun`` (m residuals) in the few ``columns`` it depends on,
    by central differences: a block of a handful of global parameters, where two evaluations
    per column cost less than an analytic derivative is worth."""
    vals = []
    for c in columns:
        h = 1e-6 * max(1.0, abs(x[c]))
        up, down = x.copy(), x.copy()
        up[c] += h
        down[c] -= h
        vals.append((fun(up) - fun(down)) / (2 * h))
    return _column_block(vals, columns, len(fun(x)) if not vals else len(vals[0]), len(x))


def _column_block(vals: list[np.ndarray], columns: list[int], m: int, n: int) -> csr_matrix:
    """The sparse (m, n) Jacobian whose ``columns`` hold ``vals`` (each (m,))."""
    if not vals or not m:
        return csr_matrix((m, n))
    rows = np.tile(np.arange(m), len(columns))
    cols = np.repeat(np.asarray(columns), m)
    return csr_matrix((np.concatenate(vals), (rows, cols)), shape=(m, n))


class GlobalBlock:
    """A block whose residuals (``_scaled``) depend on a few of the camera's parameters only
    (``_cols``), differentiated numerically (:func:`central_differences`)."""

    _cols: list[int]

    def _scaled(self, prob, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def residuals(self, prob, x: np.ndarray) -> np.ndarray:
        return self._scaled(prob, x)

    def jacobian(self, prob, x: np.ndarray) -> csr_matrix:
        return central_differences(lambda z: self._scaled(prob, z), x, self._cols)


class VerticalLines(GlobalBlock):
    """The refinement's block of vertical segments (:class:`mtvideo.calibration.people.Block`):
    one residual per segment, on the focal length, the tilt and the lens."""

    def __init__(self, seg: np.ndarray, prob) -> None:
        x0 = prob.x_start
        f, pitch, roll = math.exp(x0[0]), float(x0[1]), float(x0[2])
        self.seg = vertical_edges(seg, prob.image_size, f, pitch, roll, prob.k1_start)
        self.n_units = len(self.seg)
        self._cols = [0, 1, 2] + ([prob._lens_col] if prob.n_lens else [])

    def _scaled(self, prob, x: np.ndarray) -> np.ndarray:
        return self._scaled_batch(prob, x[None])[0]

    def _scaled_batch(self, prob, xs: np.ndarray) -> np.ndarray:
        """(P, K) the residuals under each of the P parameter vectors ``xs``."""
        up = np.array([rotations(z[1], z[2])[2] for z in xs])
        k1 = np.array([prob.k1(z) for z in xs])
        off, length = batch_offsets(self.seg, prob.image_size, np.exp(xs[:, 0]), up, k1)
        spread = np.hypot(ENDPOINT_SD_PX, math.radians(EDGE_SD_DEG) * length / 2)
        return SATURATION * np.tanh(off / spread / SATURATION)

    def jacobian(self, prob, x: np.ndarray) -> csr_matrix:
        """Central differences as :func:`central_differences`, the perturbed cameras in one
        batch."""
        steps = np.array([1e-6 * max(1.0, abs(x[c])) for c in self._cols])
        xs = np.repeat(x[None], 2 * len(self._cols), axis=0)
        for j, (c, h) in enumerate(zip(self._cols, steps, strict=True)):
            xs[2 * j, c] += h
            xs[2 * j + 1, c] -= h
        r = self._scaled_batch(prob, xs)
        vals = list((r[0::2] - r[1::2]) / (2 * steps[:, None]))
        return _column_block(vals, self._cols, self.n_units, len(x))

    def clusters(self, prob, first_unit: int) -> np.ndarray:
        del prob
        return first_unit + np.arange(self.n_units)


def vertical_cue(segments: np.ndarray):
    """The cue (:data:`mtvideo.calibration.people.Cue`) of a set of detected segments: their
    vertical edges."""
    seg = np.asarray(segments, np.float64).reshape(-1, 4)
    return lambda prob: VerticalLines(seg, prob)
