"""Registries name their entries by import path (``"package.module:attribute"``), so naming a pose
backend, a tracker or an output never imports its heavy dependencies until it is used.

Another installed package adds entries through entry points, in the groups of :data:`GROUPS`
(``[project.entry-points."mtvideo.trackers"]`` in its ``pyproject.toml``, ``iou =
"mypkg.iou:IouTracker"``); the registries read them with :mod:`importlib.metadata` when they
look a name up, so nothing has to import the package first."""

from __future__ import annotations

import importlib
from typing import Any

#: entry-point group -> what its entries name
GROUPS = {
    "mtvideo.trackers": "a tracker class (mtvideo.tracking.registry.Tracker)",
    "mtvideo.pose_backends": "a PoseEstimator subclass (mtvideo.pose.base)",
    "mtvideo.sinks": "a SinkSpec (mtvideo.pipeline.sinks)",
}


def entry_point_targets(group: str) -> dict[str, str]:
    """``name -> "module:attribute"`` of the entry points that installed packages declare in
    ``group`` (one of :data:`GROUPS`)."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=group)}


def with_entry_points(group: str, registered: dict[str, str]) -> dict[str, str]:
    """The ``registered`` entries, in their order, then the entry points of ``group`` under
    other names (a registered name wins on a clash)."""
    found = entry_point_targets(group)
    return {**registered, **{k: v for k, v in found.items() if k not in registered}}


def check_target(target: str, what: str) -> None:
    """Refuse a target that is not of the form ``module:attribute``."""
    if ":" not in target:
        raise ValueError(f"{what} target must look like 'module:attribute', got {target!r}")


def load_target(target: str) -> Any:
    """The object a ``module:attribute`` target names (imports the module)."""
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)
