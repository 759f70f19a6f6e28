"""Exporting YOLO pose weights to a compiled runtime and loading the result, through Ultralytics.

The export is Ultralytics' own (``YOLO.export``, a library call), at a fixed rectangular input,
FP32, batch 1, without NMS in the graph; the loaded model is an Ultralytics ``YOLO`` again, so its
predictor does the letterbox, decoding and NMS exactly as for the PyTorch weights.
"""

from __future__ import annotations

import logging
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

from mtvideo.pose.runtimes import EXPORT_FORMAT, ONNXRUNTIME, OPENVINO, runtime_version
from mtvideo.pose.runtimes.cache import CacheKey, build_entry, find_entry

LOG = logging.getLogger(__name__)


def cache_key(
    runtime: str, weights_sha256: str, shape: tuple[int, int], ultralytics: Any
) -> CacheKey:
    """The cache key of ``runtime``'s model of these weights at input ``shape`` (height, width)."""
    return CacheKey(
        runtime=runtime,
        runtime_version=runtime_version(runtime),
        exporter_version=f"ultralytics {ultralytics.__version__}",
        weights_sha256=weights_sha256,
        height=int(shape[0]),
        width=int(shape[1]),
    )


def _model_path(folder: Path, runtime: str) -> Path:
    """The file or folder Ultralytics loads, found by the suffix its exporter gives."""
    pattern = "*_openvino_model" if runtime == OPENVINO else "*.onnx"
    found = sorted(folder.glob(pattern))
    if not found:
        raise FileNotFoundError(f"{folder} holds no {runtime} model")
    return found[0]


def export_into(
    folder: Path, weights: Path, runtime: str, shape: tuple[int, int], ultralytics: Any
) -> None:
    """Export ``weights`` for ``runtime`` at ``shape`` and leave only the model in ``folder``.

    Ultralytics writes its export beside the weights it loaded, so it loads them through a link
    (a copy where links are not allowed) inside a scratch folder of ``folder``.
    """
    scratch = folder / "export"
    scratch.mkdir()
    link = scratch / weights.name
    try:
        link.symlink_to(weights.resolve())
    except OSError:
        shutil.copyfile(weights, link)
    model = ultralytics.YOLO(str(link), task="pose")
    with warnings.catch_warnings():  # torch's tracer warns that it is deprecated
        warnings.simplefilter("ignore")
        exported = _export(model, runtime, shape)
    made = Path(exported)
    made.rename(folder / made.name)
    shutil.rmtree(scratch)


def _export(model: Any, runtime: str, shape: tuple[int, int]) -> str:
    options: dict[str, Any] = {"simplify": False} if runtime == ONNXRUNTIME else {}
    exported = model.export(
        format=EXPORT_FORMAT[runtime],
        imgsz=(int(shape[0]), int(shape[1])),
        half=False,
        int8=False,
        dynamic=False,
        nms=False,
        batch=1,
        device="cpu",
        verbose=False,
        **options,
    )
    if not exported:
        raise RuntimeError(f"Ultralytics' {runtime} export returned no model")
    return str(exported)


def load_compiled(folder: Path, runtime: str, ultralytics: Any) -> Any:
    """An Ultralytics ``YOLO`` on the compiled model in ``folder``."""
    return ultralytics.YOLO(str(_model_path(folder, runtime)), task="pose")


def compiled_model(
    weights: Path, key: CacheKey, ultralytics: Any, shape: tuple[int, int]
) -> tuple[Any, Path]:
    """The compiled model for ``key``, from the cache or exported once into it.

    A cached entry that does not load is exported again once; a fresh export that does not
    load raises.
    """
    runtime = key.runtime
    cached = find_entry(weights, key)
    if cached is not None:
        try:
            return load_compiled(cached, runtime, ultralytics), cached
        except Exception as exc:  # a runtime rejecting a file raises its own types
            LOG.info("pose runtime: cached %s model %s does not load (%s)", runtime, cached, exc)
            shutil.rmtree(cached, ignore_errors=True)
    t0 = time.perf_counter()
    LOG.info("pose runtime: exporting %s for %s at %dx%d", weights.name, runtime, *shape[::-1])

    def export(folder: Path) -> None:
        export_into(folder, weights, runtime, shape, ultralytics)

    folder = build_entry(weights, key, export)
    elapsed = time.perf_counter() - t0
    LOG.info("pose runtime: %s model cached in %s (%.1f s)", runtime, folder, elapsed)
    return load_compiled(folder, runtime, ultralytics), folder
