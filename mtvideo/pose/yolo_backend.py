"""YOLO backend: Ultralytics YOLO pose models, with offline weights from the package registries.

The default weights are ``yolo11n-pose.pt`` (see :mod:`mtvideo.pose.weights`); any other
Ultralytics pose weights work by path. Ultralytics is imported only when a model is created, and
then quiet and offline: ``YOLO_OFFLINE`` and ``YOLO_VERBOSE=False`` are set unless the user set
them, so it never checks for updates, sends events or downloads fonts and assets.

With ``runtime`` other than ``torch`` the network runs compiled (OpenVINO or ONNX Runtime, see
:mod:`mtvideo.pose.runtimes`), exported on the first frame of each size and cached; when that is
impossible the backend says so in one warning line and runs the PyTorch weights.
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
from mtvideo.pose.runtimes import (
    AUTO,
    TORCH,
    RuntimeChoice,
    check_runtime_name,
    choose_runtime,
    quiet_runtimes,
)
from mtvideo.pose.runtimes.letterbox import letterbox_shape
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
    os.environ.setdefault("YOLO_AUTOINSTALL", "False")  # never pip-installs an export's needs
    quiet_runtimes()  # Ultralytics' OpenVINO export and backend import openvino themselves
    import ultralytics

    return ultralytics


#: the weights files Ultralytics loads here (PyTorch, eagerly checked; exported TorchScript and
#: ONNX). Any other name it takes lazily and fails on the first frame, with a long traceback.
WEIGHTS_SUFFIXES = (".pt", ".torchscript", ".onnx")


def skip_cpu_warmup(model: Any) -> None:
    """Mark Ultralytics' warm-up done before the first frame of ``model`` on the CPU.

    On the CPU its warm-up of PyTorch, OpenVINO and ONNX models runs no forward pass: it only
    imports torchvision (3-5 s of start-up here, torch._dynamo with it) so that the NMS uses
    torchvision's kernel. Without it Ultralytics runs its own NMS, written to keep the same boxes
    in the same order (checked on the example clip: identical people, docs/pose.md).
    """

    def warmed_up(predictor: Any) -> None:
        predictor.done_warmup = True

    model.add_callback("on_predict_start", warmed_up)


class YoloPoseEstimator(PoseEstimator):
    """Ultralytics YOLO pose (17 COCO keypoints, same order as OpenPifpaf).

    Args:
        weights: path of Ultralytics pose weights; ``None`` for the installed offline
            ``yolo11n-pose.pt``.
        device: ``"cpu"``, ``"cuda"`` (or ``"cuda:N"``) or ``"auto"``.
        imgsz: inference size in pixels (long edge, rounded up by Ultralytics to its stride).
        conf: minimum person confidence.
        iou: IoU threshold of the non-maximum suppression.
        runtime: ``torch`` (this class's default, for callers that build it alone), ``auto`` (the
            fastest compiled runtime installed, on the CPU; what ``process`` and ``poses`` run
            unless told), ``openvino`` or ``onnxruntime``.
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
        runtime: str = TORCH,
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
        if self.device.type == "cpu":
            skip_cpu_warmup(self._model)
        self._runtime = self._choose_runtime(runtime)
        #: compiled models by input shape (height, width), and the cache folder of each
        self._compiled: dict[tuple[int, int], Any] = {}
        self._compiled_paths: dict[tuple[int, int], str] = {}
        LOG.info("YOLO pose %s loaded on %s (imgsz %d)", self.weights.name, self.device, imgsz)

    def _choose_runtime(self, requested: str) -> RuntimeChoice:
        try:
            check_runtime_name(requested)
        except ValueError as exc:
            raise InputError(f"--runtime: {exc}") from None
        if self.device.type != "cpu":
            if requested not in (AUTO, TORCH):
                raise InputError(
                    f"--runtime {requested} runs on the CPU; use --device cpu or --runtime torch"
                )
            return RuntimeChoice(requested, TORCH)
        choice = choose_runtime(requested)
        if choice.fallback is not None:
            LOG.warning("pose runtime: running the network in PyTorch: %s", choice.fallback)
        return choice

    def _fall_back(self, reason: str) -> None:
        """Run PyTorch from now on, saying why in one line."""
        LOG.warning(
            "pose runtime %s failed, running the network in PyTorch: %s",
            self._runtime.runtime,
            reason,
        )
        self._runtime = RuntimeChoice(self._runtime.requested, TORCH, fallback=reason)
        self._compiled.clear()

    def _compiled_for(self, shape: tuple[int, int]) -> Any | None:
        """The compiled model for input ``shape`` (None: run PyTorch)."""
        if self._runtime.runtime == TORCH:
            return None
        if shape not in self._compiled:
            from mtvideo.pose.runtimes.export import cache_key, compiled_model

            try:
                key = cache_key(
                    self._runtime.runtime, self._weights_sha256(), shape, self._ultralytics
                )
                model, folder = compiled_model(self.weights, key, self._ultralytics, shape)
            except Exception as exc:  # export and runtimes raise many types
                self._fall_back(f"{type(exc).__name__}: {exc}".splitlines()[0])
                return None
            skip_cpu_warmup(model)  # compiled runtimes run on the CPU
            self._compiled[shape] = model
            self._compiled_paths[shape] = str(folder)
        return self._compiled[shape]

    def __call__(self, frame_rgb: np.ndarray) -> list[Person]:
        return self.batch([frame_rgb])[0]

    def batch(self, frames: Sequence[np.ndarray]) -> list[list[Person]]:
        if not frames:
            return []
        import cv2  # Ultralytics' own dependency, imported with it

        # Ultralytics takes NumPy images as BGR, like OpenCV. OpenCV swaps the channels in
        # 0.6 ms of CPU a 1080p frame, NumPy's reversed-stride copy in 17 ms (same bytes).
        images = [cv2.cvtColor(check_frame(frame), cv2.COLOR_RGB2BGR) for frame in frames]
        if self._runtime.runtime != TORCH:
            people = [self._compiled_people(image) for image in images]
            if all(p is not None for p in people):
                return people  # type: ignore[return-value]
        return [self._people(result) for result in self._predict(self._model, images, self.imgsz)]

    def _compiled_people(self, image: np.ndarray) -> list[Person] | None:
        """People in one BGR frame from the compiled network (None: it is not available)."""
        shape = letterbox_shape(image.shape[0], image.shape[1], self.imgsz)
        model = self._compiled_for(shape)
        if model is None:
            return None
        try:
            result = self._predict(model, [image], shape)[0]
        except Exception as exc:  # a runtime failing at inference
            self._fall_back(f"{type(exc).__name__}: {exc}".splitlines()[0])
            return None
        return self._people(result)

    def _predict(self, model: Any, images: list[np.ndarray], imgsz: Any) -> list[Any]:
        return model.predict(
            images,
            imgsz=imgsz,
            conf=self.conf,
            iou=self.iou,
            device=str(self.device),
            classes=[0],
            verbose=False,
            save=False,
        )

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
            **self._describe_runtime(),
        }

    def _describe_runtime(self) -> dict[str, Any]:
        """Which runtime ran the network (as far as the run got) and how it was chosen."""
        choice = self._runtime
        info: dict[str, Any] = {"runtime": choice.runtime, "runtime_requested": choice.requested}
        if choice.runtime != TORCH:
            info["runtime_version"] = choice.version
            info["compiled_models"] = [
                {"input_hw": list(shape), "path": path}
                for shape, path in self._compiled_paths.items()
            ]
        if choice.fallback is not None:
            info["runtime_fallback_reason"] = choice.fallback
        return info
