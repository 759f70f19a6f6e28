"""Compiled runtimes for the YOLO pose network: ``--runtime auto|torch|openvino|onnxruntime``.

``torch`` runs the network as Ultralytics loads it. ``openvino`` and ``onnxruntime`` run the same
network exported once, at the frame's letterbox shape, by Ultralytics' own exporter, and cached
beside the weights (:mod:`mtvideo.pose.runtimes.cache`); Ultralytics' predictor still does the
letterbox, the decoding and the NMS, so the people are those of the PyTorch path.

``auto`` takes the first of :data:`AUTO_ORDER` that is installed, else torch. The order is a
measurement (docs/pose.md, "Compiled runtimes"), not a benchmark at every start.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass

TORCH = "torch"
OPENVINO = "openvino"
ONNXRUNTIME = "onnxruntime"
AUTO = "auto"

#: values ``--runtime`` accepts
RUNTIME_CHOICES = (AUTO, TORCH, OPENVINO, ONNXRUNTIME)
#: the compiled runtimes ``auto`` tries, in order: those measured faster than PyTorch on the CPU
#: (docs/pose.md; ONNX Runtime was slower, so ``auto`` without OpenVINO runs PyTorch)
AUTO_ORDER = (OPENVINO,)
#: the Ultralytics export format of each compiled runtime
EXPORT_FORMAT = {OPENVINO: "openvino", ONNXRUNTIME: "onnx"}


@dataclass(frozen=True)
class RuntimeChoice:
    """The runtime a run will use and why.

    Attributes:
        requested: what was asked for (``auto``, ``torch``, ``openvino``, ``onnxruntime``).
        runtime: what will run: ``torch`` or a compiled runtime.
        version: the compiled runtime's version (``None`` for torch).
        fallback: why a requested compiled runtime is not used (``None``: it is, or none was).
    """

    requested: str
    runtime: str
    version: str | None = None
    fallback: str | None = None


def quiet_runtimes() -> None:
    """Keep the runtimes offline: OpenVINO's telemetry otherwise sends usage events from a
    background thread when a model is converted (a user-set value wins)."""
    os.environ.setdefault("OPENVINO_TELEMETRY_OPTOUT", "1")


def runtime_version(name: str) -> str:
    """The installed version of compiled runtime ``name``; raises ``ImportError`` when absent
    or when it does not import."""
    quiet_runtimes()
    module = importlib.import_module(name)
    return str(module.__version__)


def check_runtime_name(name: str) -> str:
    """``name`` if ``--runtime`` accepts it, else ``ValueError`` naming the choices."""
    if name not in RUNTIME_CHOICES:
        raise ValueError(f"unknown runtime {name!r}; choose one of: {', '.join(RUNTIME_CHOICES)}")
    return name


def choose_runtime(requested: str) -> RuntimeChoice:
    """Resolve ``requested`` to a runtime that imports here (torch when none does).

    A compiled runtime asked for by name that does not import gives torch with a ``fallback``
    reason; ``auto`` falls back silently through :data:`AUTO_ORDER` to torch.
    """
    check_runtime_name(requested)
    if requested == TORCH:
        return RuntimeChoice(requested, TORCH)
    candidates = AUTO_ORDER if requested == AUTO else (requested,)
    reasons = []
    for name in candidates:
        try:
            return RuntimeChoice(requested, name, runtime_version(name))
        except Exception as exc:  # a broken install raises more than ImportError
            reasons.append(f"{name} does not import ({type(exc).__name__}: {exc})")
    reason = "; ".join(reasons) if requested != AUTO else None
    return RuntimeChoice(requested, TORCH, fallback=reason)
