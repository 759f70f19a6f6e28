"""Camera-motion compensation: a 2×3 affine between consecutive frames.

Corners are found with ``goodFeaturesToTrack`` outside the detections (people move on their
own), followed into the next frame with pyramidal Lucas–Kanade flow, and a partial affine
(rotation, uniform scale, translation) is fitted with RANSAC. Too few tracked points or inliers
gives the identity. Frames are shrunk first (``downscale``) to keep it cheap.
"""

from __future__ import annotations

import logging

import cv2
import numpy as np

log = logging.getLogger(__name__)

IDENTITY = np.eye(2, 3)


class SparseFlowCMC:
    """Estimates the affine mapping the previous frame's pixels onto the current frame's."""

    def __init__(self, downscale: float = 2.0, min_inliers: int = 10, max_corners: int = 1000):
        self.downscale = float(downscale)
        self.min_inliers = int(min_inliers)
        self.max_corners = int(max_corners)
        self._prev_gray: np.ndarray | None = None
        self._prev_points: np.ndarray | None = None

    def _gray(self, frame_rgb: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame_rgb)
        gray = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY) if frame.ndim == 3 else frame
        if self.downscale > 1.0:
            h, w = gray.shape[:2]
            size = (max(1, round(w / self.downscale)), max(1, round(h / self.downscale)))
            gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        return gray

    def _mask(self, shape: tuple[int, ...], boxes: np.ndarray) -> np.ndarray:
        mask = np.full(shape[:2], 255, np.uint8)
        h, w = shape[:2]
        for x1, y1, x2, y2 in np.asarray(boxes, dtype=np.float64).reshape(-1, 4) / self.downscale:
            c1, r1 = int(np.clip(np.floor(x1), 0, w)), int(np.clip(np.floor(y1), 0, h))
            c2, r2 = int(np.clip(np.ceil(x2), 0, w)), int(np.clip(np.ceil(y2), 0, h))
            mask[r1:r2, c1:c2] = 0
        return mask

    def estimate(self, frame_rgb: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Affine (2, 3) from the previous frame to ``frame_rgb`` (identity on the first)."""
        gray = self._gray(frame_rgb)
        mask = self._mask(gray.shape, boxes)
        points = cv2.goodFeaturesToTrack(
            gray,
            maxCorners=self.max_corners,
            qualityLevel=0.01,
            minDistance=3,
            blockSize=3,
            mask=mask,
        )
        affine = IDENTITY.copy()
        prev_gray, prev_points = self._prev_gray, self._prev_points
        self._prev_gray, self._prev_points = gray, points
        if prev_gray is None or prev_points is None or prev_gray.shape != gray.shape:
            return affine
        if len(prev_points) < self.min_inliers:
            return affine
        moved, status, _ = cv2.calcOpticalFlowPyrLK(prev_gray, gray, prev_points, None)
        if moved is None:
            return affine
        ok = status.reshape(-1).astype(bool)  # a boolean mask (the official code indexed by 0/1)
        src = prev_points.reshape(-1, 2)[ok]
        dst = moved.reshape(-1, 2)[ok]
        if len(src) < self.min_inliers:
            return affine
        fitted, inliers = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC)
        if fitted is None or inliers is None or int(inliers.sum()) < self.min_inliers:
            log.debug("camera motion: too few inliers, assuming a static camera")
            return affine
        fitted = fitted.astype(np.float64)
        fitted[:, 2] *= self.downscale
        return fitted
