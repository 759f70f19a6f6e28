"""The tracker interface and the registry of trackers by name.

A tracker takes one frame's :class:`~mtvideo.tracking.types.Poses` (and the frame, for appearance
or camera-motion cues) and returns the frame's :class:`~mtvideo.tracking.types.Tracks`. Adding a
tracker is one module with a class of that shape and one :func:`register_tracker` line; its
constructor takes the frame rate and its own settings by keyword.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from mtvideo.errors import InputError
from mtvideo.plugins import check_target, load_target
from mtvideo.tracking.types import Poses, Tracks


class Tracker(Protocol):
    def update(self, poses: Poses, image: np.ndarray | None) -> Tracks:
        """Track one frame; ``image`` (H×W×3 RGB) is None when :attr:`needs_image` is False."""

    @property
    def needs_image(self) -> bool:
        """Whether :meth:`update` looks at the pixels."""

    def describe(self) -> dict[str, Any]:
        """Name and settings, for the summary."""


class DeepOCSortTracker:
    """Our Deep OC-SORT (:class:`~mtvideo.tracking.tracker.DeepOCSort`) behind the interface.

    Keyword settings are :class:`~mtvideo.tracking.config.TrackerConfig` fields.
    """

    name = "deepocsort"

    def __init__(self, fps: float, **settings: Any) -> None:
        from mtvideo.tracking.config import TrackerConfig
        from mtvideo.tracking.tracker import DeepOCSort

        unknown = sorted(set(settings) - set(TrackerConfig.field_names()))
        if unknown:
            known = ", ".join(TrackerConfig.field_names())
            raise InputError(
                f"--tracker-option {unknown[0]}: deepocsort has no such setting (it has {known})"
            )
        try:
            self.config = TrackerConfig(**settings)
        except (TypeError, ValueError) as exc:
            raise InputError(f"--tracker-option: {exc}") from None
        self._tracker = DeepOCSort(self.config, fps=fps)

    @property
    def needs_image(self) -> bool:
        return self.config.appearance or self.config.cmc

    def update(self, poses: Poses, image: np.ndarray | None) -> Tracks:
        return self._tracker.update(poses.boxes, poses.scores, image, poses.keypoints)

    @property
    def matches(self) -> list[tuple[int, int | None, int]]:
        """This frame's matches, confirmed or not (for :mod:`mtvideo.tracking.offline`)."""
        return self._tracker.matches

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            **{k: getattr(self.config, k) for k in self.config.field_names()},
        }


_TRACKERS: dict[str, str] = {"deepocsort": "mtvideo.tracking.registry:DeepOCSortTracker"}


def register_tracker(name: str, target: str) -> None:
    """Register a tracker class by import path, ``"package.module:ClassName"``."""
    check_target(target, "tracker")
    _TRACKERS[name] = target


def create_tracker(name: str, fps: float, **settings: Any) -> Tracker:
    """The tracker ``name`` for a video at ``fps``; :class:`InputError` for an unknown name."""
    try:
        target = _TRACKERS[name]
    except KeyError:
        known = ", ".join(sorted(_TRACKERS))
        raise InputError(f"--tracker: unknown tracker {name!r}; choose one of: {known}") from None
    return load_target(target)(fps, **settings)
