"""Registries name their entries by import path (``"package.module:attribute"``), so naming a pose
backend, a tracker or an output never imports its heavy dependencies until it is used."""

from __future__ import annotations

import importlib
from typing import Any


def check_target(target: str, what: str) -> None:
    """Refuse a target that is not of the form ``module:attribute``."""
    if ":" not in target:
        raise ValueError(f"{what} target must look like 'module:attribute', got {target!r}")


def load_target(target: str) -> Any:
    """The object a ``module:attribute`` target names (imports the module)."""
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)
