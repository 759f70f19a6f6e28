"""Where a frame's people come from: a pose backend, or a file of precomputed poses.

Both are a :class:`PoseSource`: a frame in, its people out, a description for the outputs'
metadata and the keypoint confidence below which the model treats a keypoint as missing (the
backends' confidences are not on one scale; each backend declares its own).
"""

from __future__ import annotations

import contextlib
import json
import logging
from pathlib import Path
from typing import Any, Protocol

from mtvideo.errors import InputError
from mtvideo.pose.base import DEFAULT_KEYPOINT_THRESHOLD, backend_class
from mtvideo.pose.types import Person
from mtvideo.video.frame import Frame

log = logging.getLogger(__name__)


class PoseSource(Protocol):
    keypoint_threshold: float
    #: the pose backend that made the keypoints (None: unknown), which picks the localizer
    backend: str | None

    def __call__(self, frame: Frame) -> list[Person]: ...

    def describe(self) -> dict[str, Any]: ...


class EstimatorSource:
    """A pose backend (:class:`~mtvideo.pose.select.PoseSelection`) run on every frame."""

    def __init__(self, selection: Any, keypoint_threshold: float | None = None) -> None:
        self._selection = selection
        self._estimator = selection.estimator
        self.backend: str | None = self._estimator.name or None
        own = type(self._estimator).model_keypoint_threshold
        self.keypoint_threshold = own if keypoint_threshold is None else keypoint_threshold

    def __call__(self, frame: Frame) -> list[Person]:
        return self._estimator(frame.image)

    def describe(self) -> dict[str, Any]:
        return self._selection.describe()


def _backend_threshold(name: str | None) -> float | None:
    if not name:
        return None
    try:
        return float(backend_class(str(name)).model_keypoint_threshold)
    except (InputError, ImportError, AttributeError):
        return None


def sidecar_backend(path: Path) -> str | None:
    """The pose backend a poses file's metadata sidecar names, as written (None without one)."""
    from mtvideo.pose.run import metadata_path

    sidecar = metadata_path(Path(path))
    if not sidecar.is_file():
        return None
    with contextlib.suppress(OSError, ValueError, AttributeError):
        meta = json.loads(sidecar.read_text(encoding="utf-8"))
        pose = meta.get("pose") or {}
        return pose.get("backend") or meta.get("backend")
    return None


def file_backend(path: Path) -> str | None:
    """The registered backend that made a poses file (None: unknown), as
    :attr:`PosesFileSource.backend` will say."""
    name = sidecar_backend(path)
    return name if _backend_threshold(name) is not None else None


class PosesFileSource:
    """Precomputed poses (``mtvideo poses`` output or OpenPifpaf JSON lines), by frame index.

    The keypoint threshold is that of the backend named in the file's metadata sidecar, else
    :data:`~mtvideo.pose.base.DEFAULT_KEYPOINT_THRESHOLD` (OpenPifpaf's, whose format the file
    has). Frames of the video that the file does not cover are counted in :meth:`describe`.
    """

    def __init__(
        self,
        path: Path,
        frame_count: int,
        keypoint_threshold: float | None = None,
        image_size: tuple[int, int] | None = None,
    ) -> None:
        from mtvideo.pose.jsonio import read_poses

        self.path = Path(path)
        poses = read_poses(self.path, image_size=image_size)  # keypoints range-checked
        self._by_frame = {pf.index: pf.people for pf in poses}
        if self._by_frame and max(self._by_frame) >= frame_count:
            raise InputError(
                f"poses file has frame {max(self._by_frame)} but the video has only "
                f"{frame_count} frames",
                self.path,
            )
        self.source_backend = sidecar_backend(self.path)
        own = _backend_threshold(self.source_backend)
        self.backend = self.source_backend if own is not None else None
        if keypoint_threshold is not None:
            self.keypoint_threshold = keypoint_threshold
        else:
            self.keypoint_threshold = DEFAULT_KEYPOINT_THRESHOLD if own is None else own
        self.frames_asked = 0
        self.frames_missing = 0

    def __call__(self, frame: Frame) -> list[Person]:
        self.frames_asked += 1
        people = self._by_frame.get(frame.index)
        if people is None:
            self.frames_missing += 1
            return []
        return people

    def warn_coverage(self) -> None:
        """One warning line when the file lacks some of the frames the run analysed."""
        if self.frames_missing:
            log.warning(
                "%s: %d of %d analysed frames have no poses in the file (treated as empty)",
                self.path,
                self.frames_missing,
                self.frames_asked,
            )

    def describe(self) -> dict[str, Any]:
        info: dict[str, Any] = {
            "backend": "file",
            "path": str(self.path),
            "frames": len(self._by_frame),
        }
        if self.source_backend:
            info["source_backend"] = self.source_backend
        if self.frames_missing:
            info["frames_without_poses"] = self.frames_missing
        return info
