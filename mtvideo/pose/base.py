"""The pose estimator interface and the registry of backends by name.

A backend turns one RGB frame (H×W×3 uint8) into a list of :class:`~mtvideo.pose.types.Person`
in that frame's pixels. Backends are registered by name with the import path of their class, so
naming a backend never imports torch, OpenPifpaf or Ultralytics until it is created.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from mtvideo.errors import InputError
from mtvideo.plugins import check_target, load_target, with_entry_points
from mtvideo.pose.types import Person

#: the keypoint threshold of a poses file whose backend is unknown: OpenPifpaf's, whose JSON
#: format such files have
DEFAULT_KEYPOINT_THRESHOLD = 0.15

#: backend name -> "module:ClassName"; extend with :func:`register_backend`.
_BACKENDS: dict[str, str] = {
    "openpifpaf": "mtvideo.pose.openpifpaf_backend:OpenPifpafEstimator",
    "yolo": "mtvideo.pose.yolo_backend:YoloPoseEstimator",
}


class PoseEstimator(ABC):
    """Multi-person 2D pose estimator: one RGB frame in, the people in it out.

    Subclasses implement :meth:`__call__` and may override :meth:`batch` when the model can run
    several frames at once. Keypoints are the 17 COCO keypoints in OpenPifpaf's order, in pixels of
    the frame that was passed in (whatever size the model ran at).
    """

    #: name in the registry (``--pose NAME``)
    name: ClassVar[str] = ""
    #: keypoints below this confidence count as missing for the localizer. Every backend must
    #: declare it: the detectors' confidences are not on one scale (docs/synth.md).
    model_keypoint_threshold: ClassVar[float]

    @abstractmethod
    def __call__(self, frame_rgb: np.ndarray) -> list[Person]:
        """People in one frame (H×W×3 uint8, RGB)."""

    def batch(self, frames: Sequence[np.ndarray]) -> list[list[Person]]:
        """People in each of several frames; the default runs them one by one."""
        return [self(frame) for frame in frames]

    def describe(self) -> dict[str, Any]:
        """JSON-ready description for output metadata: backend, version, weights, settings."""
        return {"backend": self.name}


def check_frame(frame_rgb: np.ndarray) -> np.ndarray:
    """Return ``frame_rgb`` as a C-contiguous H×W×3 uint8 array or raise ``ValueError``."""
    frame = np.asarray(frame_rgb)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(
            f"a pose estimator takes an H×W×3 uint8 RGB frame, got {frame.dtype} {frame.shape}"
        )
    if frame.shape[0] == 0 or frame.shape[1] == 0:
        raise ValueError(f"empty frame of shape {frame.shape}")
    return np.ascontiguousarray(frame)


def resolve_device(device: str = "auto") -> Any:
    """The ``torch.device`` for ``device``: ``"auto"`` is CUDA when available, else CPU.

    ``"cuda"`` on a machine without a GPU raises :class:`InputError`: the option cannot be used
    here, a usage error (exit 2) like any other bad option value.
    """
    import torch

    text = str(device).strip().lower()
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if text == "cpu":
        return torch.device("cpu")
    if text == "cuda" or text.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise InputError(
                f"--device {device}: CUDA is not available here; use --device cpu or auto"
            )
        return torch.device(text)
    raise InputError(f"--device must be cpu, cuda, cuda:N or auto, got {device!r}")


def register_backend(name: str, target: str) -> None:
    """Register a backend class by import path, ``"package.module:ClassName"``."""
    check_target(target, "backend")
    _BACKENDS[name] = target


def backend_targets() -> dict[str, str]:
    """Every backend by name: the registered ones, then the ``mtvideo.pose_backends`` entry
    points of installed packages."""
    return with_entry_points("mtvideo.pose_backends", _BACKENDS)


def backend_names() -> tuple[str, ...]:
    """Names of the registered backends."""
    return tuple(backend_targets())


def backend_class(name: str) -> type[PoseEstimator]:
    """The class registered as ``name``; :class:`InputError` for an unknown name."""
    targets = backend_targets()
    try:
        target = targets[name]
    except KeyError:
        known = ", ".join(sorted(targets))
        raise InputError(f"unknown pose backend {name!r}; choose one of: auto, {known}") from None
    cls = load_target(target)
    if not (isinstance(cls, type) and issubclass(cls, PoseEstimator)):
        raise TypeError(f"{target} is not a PoseEstimator subclass")
    if not isinstance(getattr(cls, "model_keypoint_threshold", None), float):
        raise TypeError(f"{target} does not declare its model_keypoint_threshold")
    return cls


def model_keypoint_threshold(name: str) -> float:
    """The localizer's keypoint threshold for poses from backend ``name``."""
    return float(backend_class(name).model_keypoint_threshold)


def create_estimator(name: str, **options: Any) -> PoseEstimator:
    """Create the backend ``name`` with its constructor ``options``."""
    return backend_class(name)(**options)
