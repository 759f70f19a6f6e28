"""The tracker interface and the registry of trackers by name.

A tracker takes one frame's :class:`~mtvideo.tracking.types.Poses` (and the frame, for appearance
or camera-motion cues) and returns the frame's :class:`~mtvideo.tracking.types.Tracks`. A tracker
that also reports its matches and its confirmation count (:class:`OfflineTracker`) gets the
offline completion (:mod:`mtvideo.tracking.offline`); either way the stages receive
:class:`~mtvideo.tracking.offline.TrackedFrame`. Adding a tracker is one module with a class of
that shape, whose constructor takes the frame rate and its own settings by keyword, and one
:func:`register_tracker` line or one ``mtvideo.trackers`` entry point (:mod:`mtvideo.plugins`);
``--tracker NAME`` selects it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from mtvideo.errors import InputError
from mtvideo.plugins import check_target, load_target, with_entry_points
from mtvideo.tracking.types import Poses, Tracks

GROUP = "mtvideo.trackers"


@runtime_checkable
class Tracker(Protocol):
    """What the pipeline calls on every tracker."""

    def update(self, poses: Poses, image: np.ndarray | None) -> Tracks:
        """Track one frame; ``image`` (H×W×3 RGB) is None when :attr:`needs_image` is False."""

    @property
    def needs_image(self) -> bool:
        """Whether :meth:`update` looks at the pixels."""

    def describe(self) -> dict[str, Any]:
        """Name and settings, for the summary."""


@runtime_checkable
class OfflineTracker(Tracker, Protocol):
    """A tracker the offline completion can hold back frames for (``--complete-tracks``,
    ``--interpolate-gap``): after each :meth:`update` it reports every match of the frame."""

    @property
    def matches(self) -> list[tuple[int, int | None, int]]:
        """This frame's matches as (internal id, public id or None while unconfirmed,
        detection index), confirmed or not."""

    @property
    def min_hits(self) -> int:
        """Matches before a track is output (the completion's lag)."""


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

    @property
    def min_hits(self) -> int:
        return self.config.min_hits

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


def tracker_targets() -> dict[str, str]:
    """Every tracker by name: the registered ones, then the ``mtvideo.trackers`` entry points
    of installed packages."""
    return with_entry_points(GROUP, _TRACKERS)


def check_tracker_name(name: str) -> str:
    """The import path of tracker ``name``; :class:`InputError` for an unknown name."""
    targets = tracker_targets()
    if name not in targets:
        known = ", ".join(sorted(targets))
        raise InputError(f"--tracker: unknown tracker {name!r}; choose one of: {known}")
    return targets[name]


def create_tracker(name: str, fps: float, **settings: Any) -> Tracker:
    """The tracker ``name`` for a video at ``fps``; :class:`InputError` for an unknown name."""
    tracker = load_target(check_tracker_name(name))(fps, **settings)
    if not isinstance(tracker, Tracker):
        raise InputError(f"--tracker {name}: {type(tracker).__name__} lacks update/describe")
    return tracker
