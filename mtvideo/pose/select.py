"""Choosing the pose backend: ``--pose auto|openpifpaf|yolo``.

``auto`` takes OpenPifpaf (the paper's estimator) when it imports and its checkpoint is cached or
can be downloaded, and otherwise YOLO with its offline weights, logging one warning line that says
why. Whatever was chosen is described by :meth:`PoseSelection.describe` for output metadata.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mtvideo.errors import InputError, ResourceError
from mtvideo.pose.base import PoseEstimator, backend_names, create_estimator

LOG = logging.getLogger(__name__)

AUTO = "auto"

#: options that only one backend takes (name -> backend)
_BACKEND_OPTIONS = {
    "long_edge": "openpifpaf",
    "keypoint_threshold": "openpifpaf",
    "instance_threshold": "openpifpaf",
    "imgsz": "yolo",
    "conf": "yolo",
    # OpenPifpaf has no compiled runtime here: its checkpoints cannot be fetched to test one
    "runtime": "yolo",
}


def pose_choices() -> tuple[str, ...]:
    """Values ``--pose`` accepts."""
    return (AUTO, *backend_names())


@dataclass(frozen=True)
class PoseSelection:
    """The estimator in use and how it was chosen.

    Attributes:
        estimator: the backend, ready to run.
        requested: what the user asked for (``auto``, ``openpifpaf``, ``yolo``, ...).
        fallback: why ``auto`` did not take OpenPifpaf, or ``None``.
    """

    estimator: PoseEstimator
    requested: str
    fallback: str | None = None

    @property
    def name(self) -> str:
        return self.estimator.name

    def describe(self) -> dict[str, Any]:
        """Backend, version, weights and settings, plus how the backend was chosen."""
        info = dict(self.estimator.describe())
        info["requested"] = self.requested
        if self.fallback is not None:
            info["fallback_reason"] = self.fallback
        return info


def openpifpaf_unavailable(checkpoint: str | Path | None) -> str | None:
    """Why OpenPifpaf cannot run here (``None`` if it can); downloads a missing checkpoint.

    The cheap checks come first (is it installed, is the checkpoint cached or downloadable) so
    that a machine without the checkpoint falls back to YOLO without paying OpenPifpaf's import.
    """
    import importlib.util

    if importlib.util.find_spec("openpifpaf") is None:
        return "openpifpaf is not installed"
    from mtvideo.pose.weights import fetch_openpifpaf_checkpoint, resolve_openpifpaf_checkpoint

    try:
        source = resolve_openpifpaf_checkpoint(checkpoint)  # InputError for a bad name or path
        if not source.available:
            try:
                fetch_openpifpaf_checkpoint(source)
            except ResourceError:
                return (
                    f"OpenPifpaf checkpoint {source.name!r} is not cached and cannot be "
                    f"downloaded (to use it, save {source.url} as {source.path})"
                )
        from mtvideo.compat import import_openpifpaf

        import_openpifpaf()
    except (ImportError, OSError, AttributeError, RuntimeError) as exc:
        return f"openpifpaf does not import ({type(exc).__name__}: {exc})"
    return None


def select_estimator(
    pose: str = AUTO,
    *,
    device: str = "auto",
    checkpoint: str | Path | None = None,
    **options: Any,
) -> PoseSelection:
    """Create the pose backend ``pose`` (or choose one for ``auto``).

    Args:
        pose: ``auto`` or a registered backend name.
        device: ``cpu``, ``cuda`` or ``auto``.
        checkpoint: OpenPifpaf checkpoint name or path, or YOLO weights path, for the backend
            chosen (with ``auto`` it is the OpenPifpaf checkpoint).
        options: backend options left at ``None`` take the backend's default:
            ``long_edge``, ``keypoint_threshold``, ``instance_threshold`` (OpenPifpaf),
            ``imgsz``, ``conf``, ``runtime`` (YOLO).
    """
    unknown = sorted(set(options) - set(_BACKEND_OPTIONS))
    if unknown:
        raise TypeError(f"select_estimator got unknown options: {', '.join(unknown)}")
    given = {k: v for k, v in options.items() if v is not None}
    if given.get("runtime") in ("auto", "torch") and pose not in ("yolo", AUTO):
        given.pop("runtime")  # what OpenPifpaf runs anyway (auto keeps it for YOLO's fallback)
    if pose != AUTO and pose not in backend_names():
        choices = ", ".join(pose_choices())
        raise InputError(f"unknown pose backend {pose!r}; choose one of: {choices}")
    if pose != AUTO:
        wrong = [k for k in given if _BACKEND_OPTIONS[k] != pose]
        if wrong:
            flags = ", ".join("--" + k.replace("_", "-") for k in wrong)
            raise InputError(f"{flags}: not an option of --pose {pose}")
        return PoseSelection(_create(pose, device, checkpoint, given), requested=pose)

    reason = openpifpaf_unavailable(checkpoint)
    if reason is None:
        return PoseSelection(_create("openpifpaf", device, checkpoint, given), requested=AUTO)
    LOG.warning("pose: using YOLO because %s", reason)
    return PoseSelection(_create("yolo", device, None, given), requested=AUTO, fallback=reason)


def _create(
    backend: str, device: str, checkpoint: str | Path | None, given: dict[str, Any]
) -> PoseEstimator:
    kwargs = {k: v for k, v in given.items() if _BACKEND_OPTIONS[k] == backend}
    if checkpoint is not None:
        kwargs["weights" if backend == "yolo" else "checkpoint"] = checkpoint
    return create_estimator(backend, device=device, **kwargs)
