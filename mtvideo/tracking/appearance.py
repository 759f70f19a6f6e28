"""Appearance descriptors: a keypoint-anchored colour histogram, or a TorchScript ReID model.

An appearance model is any callable ``model(frame_rgb, boxes, keypoints) -> (N, D)`` returning
unit-norm rows, so that a dot product is a similarity in [0, 1] (colour) or [-1, 1] (ReID).

The colour descriptor takes HSV histograms (hue × saturation, plus value for grey clothes) over
body regions: the torso (the quadrilateral of shoulders and hips), the arms and the thighs and
shins (thick segments between the joints). Each region's histogram is normalised to sum 1 and
square-rooted, so the dot product of two regions is their Bhattacharyya coefficient; regions
are weighted by the mean confidence of their keypoints and the weights are folded in as
``sqrt(w / Σw)``, so the dot product of two descriptors is a confidence-weighted mean of the
regions' Bhattacharyya coefficients. Without keypoints, horizontal bands of the box stand in for
torso and legs.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from mtvideo.errors import InputError
from mtvideo.pose.types import Keypoint

H_BINS, S_BINS, V_BINS = 16, 4, 8
#: keypoints below this confidence do not anchor a region
KEYPOINT_MIN_CONF = 0.2
_K = Keypoint
#: region name → list of limb segments (or the torso polygon) as keypoint indices
REGIONS: dict[str, tuple[tuple[int, ...], ...]] = {
    "torso": ((_K.LEFT_SHOULDER, _K.RIGHT_SHOULDER, _K.RIGHT_HIP, _K.LEFT_HIP),),
    "arms": (
        (_K.LEFT_SHOULDER, _K.LEFT_ELBOW),
        (_K.LEFT_ELBOW, _K.LEFT_WRIST),
        (_K.RIGHT_SHOULDER, _K.RIGHT_ELBOW),
        (_K.RIGHT_ELBOW, _K.RIGHT_WRIST),
    ),
    "thighs": ((_K.LEFT_HIP, _K.LEFT_KNEE), (_K.RIGHT_HIP, _K.RIGHT_KNEE)),
    "shins": ((_K.LEFT_KNEE, _K.LEFT_ANKLE), (_K.RIGHT_KNEE, _K.RIGHT_ANKLE)),
}
#: without keypoints: bands of the box (fractions of its height, central 60 % of its width),
#: stored in the slots of the regions they stand in for, so every descriptor has one layout
BOX_BANDS = {"torso": (0.18, 0.5), "thighs": (0.5, 0.95)}
DIM = (H_BINS * S_BINS + V_BINS) * len(REGIONS)


class AppearanceModel(Protocol):
    def __call__(
        self, frame_rgb: np.ndarray, boxes: np.ndarray, keypoints: np.ndarray | None
    ) -> np.ndarray: ...


def _region_hist(hsv: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    if int(np.count_nonzero(mask)) < 4:
        return None
    hs = cv2.calcHist([hsv], [0, 1], mask, [H_BINS, S_BINS], [0, 180, 0, 256]).reshape(-1)
    v = cv2.calcHist([hsv], [2], mask, [V_BINS], [0, 256]).reshape(-1)
    hist = np.concatenate([hs, v]).astype(np.float64)
    total = hist.sum()
    if total <= 0:
        return None
    return np.sqrt(hist / total)  # HS and V each sum to half: unit norm, BC = their mean


def _combine(parts: list[tuple[np.ndarray | None, float]]) -> np.ndarray:
    dim = H_BINS * S_BINS + V_BINS
    usable = [(h, w) for h, w in parts if h is not None and w > 0]
    out = np.zeros(dim * len(parts))
    total = sum(w for _, w in usable)
    if total <= 0:
        return out
    for i, (h, w) in enumerate(parts):
        if h is not None and w > 0:
            out[i * dim : (i + 1) * dim] = h * np.sqrt(w / total)
    return out


class ColourDescriptor:
    """The keypoint-anchored colour descriptor (see the module docstring)."""

    def __call__(
        self, frame_rgb: np.ndarray, boxes: np.ndarray, keypoints: np.ndarray | None = None
    ) -> np.ndarray:
        frame = np.asarray(frame_rgb)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"frame_rgb must be (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        rows = []
        for i, box in enumerate(boxes):
            kps = None if keypoints is None else np.asarray(keypoints[i], dtype=np.float64)
            rows.append(self._one(frame, box, kps))
        return np.stack(rows) if rows else np.zeros((0, DIM))

    def _one(self, frame: np.ndarray, box: np.ndarray, kps: np.ndarray | None) -> np.ndarray:
        fh, fw = frame.shape[:2]
        x1, y1 = int(np.clip(np.floor(box[0]), 0, fw)), int(np.clip(np.floor(box[1]), 0, fh))
        x2, y2 = int(np.clip(np.ceil(box[2]), 0, fw)), int(np.clip(np.ceil(box[3]), 0, fh))
        if x2 - x1 < 2 or y2 - y1 < 2:
            return _combine([(None, 0.0)] * len(REGIONS))
        crop = np.ascontiguousarray(frame[y1:y2, x1:x2])
        hsv = cv2.cvtColor(crop, cv2.COLOR_RGB2HSV)
        ch, cw = hsv.shape[:2]
        parts: list[tuple[np.ndarray | None, float]] = []
        if kps is None:
            bw = box[2] - box[0]
            bh = box[3] - box[1]
            for name in REGIONS:
                if name not in BOX_BANDS:
                    parts.append((None, 0.0))
                    continue
                lo, hi = BOX_BANDS[name]
                mask = np.zeros((ch, cw), np.uint8)
                r1, r2 = round(box[1] + lo * bh) - y1, round(box[1] + hi * bh) - y1
                c1, c2 = round(box[0] + 0.2 * bw) - x1, round(box[0] + 0.8 * bw) - x1
                mask[max(r1, 0) : max(r2, 0), max(c1, 0) : max(c2, 0)] = 255
                parts.append((_region_hist(hsv, mask), 1.0))
            return _combine(parts)
        pts = kps[:, :2] - np.array([x1, y1])
        conf = kps[:, 2]
        torso_h = _torso_height(kps)
        thickness = (
            max(2, round(0.18 * torso_h)) if torso_h > 0 else max(2, round(0.08 * (y2 - y1)))
        )
        for segments in REGIONS.values():
            mask = np.zeros((ch, cw), np.uint8)
            confs = []
            for seg in segments:
                c = conf[list(seg)]
                if (c < KEYPOINT_MIN_CONF).any():
                    continue
                confs.append(float(c.mean()))
                p = np.round(pts[list(seg)]).astype(np.int32)
                if len(seg) == 4:
                    cv2.fillConvexPoly(mask, p, 255)
                else:
                    cv2.line(mask, tuple(map(int, p[0])), tuple(map(int, p[1])), 255, thickness)
            weight = float(np.mean(confs)) if confs else 0.0
            parts.append((_region_hist(hsv, mask) if confs else None, weight))
        return _combine(parts)


def _torso_height(kps: np.ndarray) -> float:
    shoulders = kps[[_K.LEFT_SHOULDER, _K.RIGHT_SHOULDER]]
    hips = kps[[_K.LEFT_HIP, _K.RIGHT_HIP]]
    if (shoulders[:, 2] < KEYPOINT_MIN_CONF).all() or (hips[:, 2] < KEYPOINT_MIN_CONF).all():
        return 0.0
    s = shoulders[shoulders[:, 2] >= KEYPOINT_MIN_CONF, :2].mean(axis=0)
    h = hips[hips[:, 2] >= KEYPOINT_MIN_CONF, :2].mean(axis=0)
    return float(np.linalg.norm(s - h))


class TorchScriptReID:
    """A TorchScript ReID network: crops resized to ``size`` (W, H), ImageNet-normalised, RGB."""

    MEAN = np.array([0.485, 0.456, 0.406])
    STD = np.array([0.229, 0.224, 0.225])

    def __init__(self, path: str | Path, size: tuple[int, int] = (128, 256)) -> None:
        import torch

        path = Path(path)
        if not path.is_file():
            raise InputError("ReID model not found (give the path of a TorchScript file)", path)
        try:
            with warnings.catch_warnings():  # torch ≥ 2.10 marks TorchScript as deprecated
                warnings.simplefilter("ignore", FutureWarning)
                self._model = torch.jit.load(str(path), map_location="cpu").eval()
        except Exception as exc:  # torch raises RuntimeError or ValueError on bad files
            raise InputError(f"not a TorchScript model ({exc.__class__.__name__})", path) from exc
        self._torch = torch
        self.size = size

    def __call__(
        self, frame_rgb: np.ndarray, boxes: np.ndarray, keypoints: np.ndarray | None = None
    ) -> np.ndarray:
        torch = self._torch
        fh, fw = frame_rgb.shape[:2]
        crops = []
        for x1, y1, x2, y2 in np.asarray(boxes, dtype=np.float64).reshape(-1, 4):
            c1, r1 = int(np.clip(x1, 0, fw - 1)), int(np.clip(y1, 0, fh - 1))
            c2, r2 = max(int(np.clip(x2, 0, fw)), c1 + 1), max(int(np.clip(y2, 0, fh)), r1 + 1)
            crop = cv2.resize(frame_rgb[r1:r2, c1:c2], self.size, interpolation=cv2.INTER_LINEAR)
            crops.append((crop / 255.0 - self.MEAN) / self.STD)
        if not crops:
            return np.zeros((0, 1))
        batch = torch.from_numpy(np.stack(crops).transpose(0, 3, 1, 2).astype(np.float32))
        with torch.no_grad():
            feats = self._model(batch)
        feats = np.asarray(feats.reshape(len(crops), -1).cpu().numpy(), dtype=np.float64)
        norms = np.linalg.norm(feats, axis=1, keepdims=True)
        return feats / np.maximum(norms, 1e-12)


def make_appearance_model(reid_model: str | None) -> AppearanceModel:
    """The TorchScript model at ``reid_model``, or the colour descriptor when None."""
    return TorchScriptReID(reid_model) if reid_model else ColourDescriptor()
