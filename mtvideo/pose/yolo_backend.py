"""YOLO backend: Ultralytics YOLO pose models, with offline weights from the package registries.

The default weights are ``yolo11n-pose.pt`` (see :mod:`mtvideo.pose.weights`); any other
Ultralytics pose weights work by path. Ultralytics is imported only when a model is created, and
then quiet and offline: ``YOLO_OFFLINE`` and ``YOLO_VERBOSE=False`` are set unless the user set
them, so it never checks for updates, sends events or downloads fonts and assets.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from mtvideo.errors import InputError
from mtvideo.io_utils import file_digest
from mtvideo.pose.base import PoseEstimator, check_frame, resolve_device
from mtvideo.pose.types import N_KEYPOINTS, Person
from mtvideo.pose.weights import resolve_yolo_weights

LOG = logging.getLogger(__name__)

#: inference size: small, distant pedestrians need >= 1280 on a 768-pixel-wide frame
DEFAULT_IMGSZ = 1280
DEFAULT_CONF = 0.25
DEFAULT_IOU = 0.7


def import_ultralytics() -> ModuleType:
    """Import Ultralytics quiet and offline (user-set environment values win)."""
    os.environ.setdefault("YOLO_OFFLINE", "1")
    os.environ.setdefault("YOLO_VERBOSE", "False")
    import ultralytics

    return ultralytics


#: the weights files Ultralytics loads here (PyTorch, eagerly checked; exported TorchScript and
#: ONNX). Any other name it takes lazily and fails on the first frame, with a long traceback.
WEIGHTS_SUFFIXES = (".pt", ".torchscript", ".onnx")


class YoloPoseEstimator(PoseEstimator):
    """Ultralytics YOLO pose (17 COCO keypoints, same order as OpenPifpaf).

    Args:
        weights: path of Ultralytics pose weights; ``None`` for the installed offline
            ``yolo11n-pose.pt``.
        device: ``"cpu"``, ``"cuda"`` (or ``"cuda:N"``) or ``"auto"``.
        imgsz: inference size in pixels (long edge, rounded up by Ultralytics to its stride).
        conf: minimum person confidence.
        iou: IoU threshold of the non-maximum suppression.
    """

    name = "yolo"
    #: the localizer's keypoint threshold: YOLO11-pose reaches the training data's missing
    #: rates at 0.5 (docs/synth.md)
    model_keypoint_threshold = 0.5

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        device: str = "auto",
        imgsz: int = DEFAULT_IMGSZ,
        conf: float = DEFAULT_CONF,
        iou: float = DEFAULT_IOU,
    ) -> None:
        if imgsz < 32:
            raise InputError(f"--imgsz must be at least 32 pixels, got {imgsz}")
        if not 0.0 <= conf <= 1.0:
            raise InputError(f"the YOLO confidence threshold must lie in [0, 1], got {conf}")
        if not 0.0 < iou <= 1.0:
            raise InputError(f"the YOLO IoU threshold must lie in (0, 1], got {iou}")
        self.weights = resolve_yolo_weights(weights)
        if self.weights.suffix.lower() not in WEIGHTS_SUFFIXES:  # else refused at the 1st frame
            raise InputError(
                f"not Ultralytics YOLO weights: their file name ends in "
                f"{', '.join(WEIGHTS_SUFFIXES)}, not {self.weights.suffix or 'nothing'!r}",
                self.weights,
            )
        self.device = resolve_device(device)
        self._sha256: str | None = None
        self.imgsz = int(imgsz)
        self.conf = float(conf)
        self.iou = float(iou)
        self._ultralytics = import_ultralytics()
        try:
            self._model = self._ultralytics.YOLO(str(self.weights), task="pose")
        except Exception as exc:  # Ultralytics raises many types for a bad file
            raise InputError(
                f"not Ultralytics YOLO weights ({type(exc).__name__}: {exc})", self.weights
            ) from None
        if self._model.task != "pose":
            raise InputError(
                f"these YOLO weights are for task {self._model.task!r}, not pose", self.weights
            )
        yaml = getattr(self._model.model, "yaml", None)
        kpt_shape = yaml.get("kpt_shape") if isinstance(yaml, dict) else None
        if kpt_shape is not None and int(kpt_shape[0]) != N_KEYPOINTS:
            raise InputError(
                f"these YOLO weights predict {kpt_shape[0]} keypoints, not the 17 COCO ones",
                self.weights,
            )
        LOG.info("YOLO pose %s loaded on %s (imgsz %d)", self.weights.name, self.device, imgsz)

    def __call__(self, frame_rgb: np.ndarray) -> list[Person]:
        return self.batch([frame_rgb])[0]

    def batch(self, frames: Sequence[np.ndarray]) -> list[list[Person]]:
        if not frames:
            return []
        # Ultralytics takes NumPy images as BGR, like OpenCV
        images = [np.ascontiguousarray(check_frame(frame)[:, :, ::-1]) for frame in frames]
        results = self._model.predict(
            images,
            imgsz=self.imgsz,
            conf=self.conf,
            iou=self.iou,
            device=str(self.device),
            classes=[0],
            verbose=False,
            save=False,
        )
        return [self._people(result) for result in results]

    @staticmethod
    def _people(result: Any) -> list[Person]:
        if result.boxes is None or result.keypoints is None or len(result.boxes) == 0:
            return []
        boxes = result.boxes.xyxy.cpu().numpy().astype(np.float32)
        scores = result.boxes.conf.cpu().numpy().astype(np.float32)
        keypoints = result.keypoints.data.cpu().numpy().astype(np.float32)
        if keypoints.shape[-1] == 2:  # weights without keypoint visibility
            keypoints = np.concatenate([keypoints, np.ones_like(keypoints[..., :1])], axis=-1)
        keypoints[..., 2] = np.clip(keypoints[..., 2], 0.0, 1.0)
        # Ultralytics reports keypoints it did not find at (0, 0) with low confidence
        missing = (keypoints[..., 0] == 0) & (keypoints[..., 1] == 0)
        keypoints[missing, 2] = 0.0
        return [
            Person(keypoints=kps, bbox=box, score=float(score))
            for kps, box, score in zip(keypoints, boxes, scores, strict=True)
        ]

    def _weights_sha256(self) -> str:
        if self._sha256 is None:
            self._sha256 = file_digest(self.weights)
        return self._sha256

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "version": str(self._ultralytics.__version__),
            "weights": str(self.weights),
            "weights_sha256": self._weights_sha256(),
            "device": str(self.device),
            "imgsz": self.imgsz,
            "conf": self.conf,
            "iou": self.iou,
        }
