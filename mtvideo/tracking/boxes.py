"""Box geometry for the tracker: IoU, the Kalman observation form, motion directions.

Boxes are ``(N, 4)`` float arrays ``x1, y1, x2, y2`` in pixels. Coordinates may be negative
(people half outside the frame); nothing here treats a sign or a sum as a flag.
"""

from __future__ import annotations

import numpy as np

#: Added to the box height in the aspect ratio ``w / (h + eps)``, as the official code does.
ASPECT_EPS = 1e-6
#: Added to the norm of a displacement before dividing, as the official code does.
DIRECTION_EPS = 1e-6


def iou_matrix(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """Intersection over union of every box in ``boxes_a`` (N, 4) with every box in ``boxes_b``.

    Returns (N, M). Degenerate pairs whose union is zero get IoU 0 rather than NaN.
    """
    a = np.asarray(boxes_a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(boxes_b, dtype=np.float64).reshape(-1, 4)
    ax1, ay1, ax2, ay2 = (a[:, i : i + 1] for i in range(4))
    bx1, by1, bx2, by2 = (b[:, i] for i in range(4))
    iw = np.maximum(0.0, np.minimum(ax2, bx2) - np.maximum(ax1, bx1))
    ih = np.maximum(0.0, np.minimum(ay2, by2) - np.maximum(ay1, by1))
    inter = iw * ih
    union = (ax2 - ax1) * (ay2 - ay1) + (bx2 - bx1) * (by2 - by1) - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        out = inter / union
    out[~np.isfinite(out)] = 0.0
    return out


def box_to_z(box: np.ndarray) -> np.ndarray:
    """Box ``x1, y1, x2, y2`` → observation ``(u, v, s, r)``: centre, area, aspect ``w/h``."""
    x1, y1, x2, y2 = (float(c) for c in np.asarray(box, dtype=np.float64).reshape(-1)[:4])
    w = x2 - x1
    h = y2 - y1
    return np.array([x1 + w / 2.0, y1 + h / 2.0, w * h, w / (h + ASPECT_EPS)])


def z_to_box(z: np.ndarray) -> np.ndarray:
    """State or observation ``(u, v, s, r, ...)`` → box ``x1, y1, x2, y2`` (NaN if s·r < 0)."""
    u, v, s, r = (float(c) for c in np.asarray(z, dtype=np.float64).reshape(-1)[:4])
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.sqrt(s * r)
        h = s / w
    return np.array([u - w / 2.0, v - h / 2.0, u + w / 2.0, v + h / 2.0])


def centres(boxes: np.ndarray) -> np.ndarray:
    """(N, 2) centres ``cx, cy`` of (N, 4) boxes."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2]) / 2.0, (b[:, 1] + b[:, 3]) / 2.0], axis=1)


def direction(box_from: np.ndarray, box_to: np.ndarray) -> np.ndarray:
    """Unit vector ``(dy, dx)`` from the centre of ``box_from`` to that of ``box_to``.

    The ``(dy, dx)`` order is the official code's; the norm gets ``+1e-6`` so equal boxes give 0.
    """
    c = centres(np.stack([np.asarray(box_from)[:4], np.asarray(box_to)[:4]]))
    dy = c[1, 1] - c[0, 1]
    dx = c[1, 0] - c[0, 0]
    norm = np.sqrt(dy * dy + dx * dx) + DIRECTION_EPS
    return np.array([dy / norm, dx / norm])


def directions(boxes_from: np.ndarray, boxes_to: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions from each of M ``boxes_from`` to each of N ``boxes_to``: (dy, dx), (M, N)."""
    c_from = centres(boxes_from)
    c_to = centres(boxes_to)
    dx = c_to[None, :, 0] - c_from[:, None, 0]
    dy = c_to[None, :, 1] - c_from[:, None, 1]
    norm = np.sqrt(dx**2 + dy**2) + DIRECTION_EPS
    return dy / norm, dx / norm


def xywh_to_xyxy(boxes: np.ndarray) -> np.ndarray:
    """MOTChallenge ``left, top, width, height`` → ``x1, y1, x2, y2``."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)


def xyxy_to_xywh(boxes: np.ndarray) -> np.ndarray:
    """``x1, y1, x2, y2`` → MOTChallenge ``left, top, width, height``."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], axis=1)
