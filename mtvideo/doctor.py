"""Environment checks behind ``mtvideo doctor``.

Each check says what it found and, when something is missing, how to fix it. ``required`` marks
what the main job (``mtvideo process``) cannot run without.
"""

from __future__ import annotations

import importlib
import platform
import sys
from dataclasses import dataclass
from typing import Literal

from mtvideo import paths

Status = Literal["ok", "warn", "fail"]
SETUP_HINT = "run scripts/setup.sh (or `make setup`) from the repository"


@dataclass(frozen=True)
class Check:
    name: str
    status: Status
    detail: str
    required: bool = True
    fix: str = SETUP_HINT


def _python() -> Check:
    ok = sys.version_info >= (3, 11)
    return Check(
        "python",
        "ok" if ok else "fail",
        f"{platform.python_version()} ({sys.executable})",
        fix="mtvideo needs Python 3.11 or newer",
    )


def _torch() -> Check:
    try:
        import torch
    except ImportError as exc:
        return Check("torch", "fail", f"not importable ({exc})")
    cuda = torch.cuda.is_available()
    device = f"cuda ({torch.cuda.get_device_name(0)})" if cuda else "cpu"
    return Check(
        "torch", "ok", f"{torch.__version__}, device {device}, {torch.get_num_threads()} threads"
    )


def _openpifpaf() -> list[Check]:
    try:
        from mtvideo.compat import import_openpifpaf

        openpifpaf = import_openpifpaf()
    except Exception as exc:  # a broken C++ extension raises OSError/RuntimeError on import
        return [
            Check(
                "openpifpaf",
                "warn",
                f"not importable ({type(exc).__name__}: {exc}); the yolo backend still works",
                required=False,
            )
        ]
    checks = [Check("openpifpaf", "ok", f"{openpifpaf.__version__}", required=False)]
    try:
        import torch

        torch.classes.openpifpaf_decoder.CifCaf  # noqa: B018 - loading the class is the check
        checks.append(Check("openpifpaf C++ decoder", "ok", "CifCaf loads", required=False))
    except Exception as exc:
        checks.append(
            Check("openpifpaf C++ decoder", "warn", f"does not load ({exc})", required=False)
        )
    return checks


def _pyav() -> Check:
    try:
        import av
        import av.codec
    except ImportError as exc:
        return Check("PyAV (video I/O)", "fail", f"not importable ({exc})")
    try:
        av.codec.Codec("libx264", "w")
        detail = f"{av.__version__}, FFmpeg {av.library_versions.get('libavcodec')}, libx264 ok"
        return Check("PyAV (video I/O)", "ok", detail)
    except Exception:
        return Check(
            "PyAV (video I/O)",
            "fail",
            f"{av.__version__} has no libx264 encoder",
            fix="pip install --force-reinstall av (the PyPI wheels include libx264)",
        )


def _pose_weights() -> list[Check]:
    checks = []
    yolo = paths.weights_dir() / "yolo11n-pose.pt"
    try:
        importlib.import_module("ultralytics")
        have_ultra = True
    except Exception:
        have_ultra = False
    if yolo.is_file() and have_ultra:
        checks.append(Check("pose backend yolo", "ok", f"weights {yolo}"))
    else:
        why = "ultralytics not importable" if not have_ultra else f"weights missing at {yolo}"
        checks.append(Check("pose backend yolo", "fail", why))
    try:
        from mtvideo.pose.weights import resolve_openpifpaf_checkpoint

        source = resolve_openpifpaf_checkpoint(None)
    except Exception as exc:  # openpifpaf missing or broken: reported by its own check
        checks.append(Check("pose backend openpifpaf", "warn", f"unavailable ({exc})", False))
        return checks
    if source.available:
        checks.append(Check("pose backend openpifpaf", "ok", f"checkpoint {source.path}", False))
    else:
        checks.append(
            Check(
                "pose backend openpifpaf",
                "warn",
                f"{source.name} not cached at {source.path}: downloaded on first use "
                f"(needs internet, {source.url}); `--pose yolo` works offline",
                required=False,
            )
        )
    return checks


def _pose_runtime() -> Check:
    """Which runtime ``--runtime auto`` would run the YOLO network on, and what is cached."""
    from mtvideo.pose.runtimes import ONNXRUNTIME, OPENVINO, choose_runtime, runtime_version

    found = []
    for name in (OPENVINO, ONNXRUNTIME):
        try:
            found.append(f"{name} {runtime_version(name)}")
        except Exception as exc:  # a broken install raises more than ImportError
            found.append(f"{name} not importable ({type(exc).__name__})")
    chosen = choose_runtime("auto").runtime
    cache = paths.weights_dir() / "yolo11n-pose.compiled"
    cached = sorted(p.name for p in cache.glob("*")) if cache.is_dir() else []
    detail = f"auto runs {chosen}; " + ", ".join(found) + f"; {len(cached)} compiled in {cache}"
    if chosen == "torch":
        return Check(
            "pose runtime",
            "warn",
            detail,
            required=False,
            fix="pip install openvino for a faster YOLO network on the CPU",
        )
    return Check("pose runtime", "ok", detail, required=False)


def _model_weights() -> Check:
    """Load the shipped checkpoint for real: a truncated or foreign file fails here, not later."""
    from mtvideo.errors import MtvideoError
    from mtvideo.model.checkpoint import default_weights_path, load_checkpoint

    found = default_weights_path()
    if found is None:
        return Check(
            "MonoTransmotion weights",
            "fail",
            f"no shipped checkpoint in {paths.PACKAGE_WEIGHTS}",
            fix="reinstall mtvideo from a release or train one with `mtvideo train`",
        )
    try:
        model, info = load_checkpoint(found)
    except MtvideoError as exc:
        return Check("MonoTransmotion weights", "fail", str(exc), fix="reinstall mtvideo")
    stored = info.get("shipped_from", {}).get("storage", "float32")
    kinds = f"{model.localizer_kind} localizer + {model.predictor_kind} predictor"
    size = found.stat().st_size / 1e6
    detail = f"{found.name} ({size:.1f} MB, {stored}): {kinds}"
    return Check("MonoTransmotion weights", "ok", detail)


def _caches() -> Check:
    return Check(
        "cache folders",
        "ok",
        f"mtvideo {paths.cache_dir()}; torch {paths.torch_checkpoint_dir()}; "
        f"weights {paths.weights_dir()}",
        required=False,
    )


def run_checks() -> list[Check]:
    """Run every check; cheap enough to call on each ``doctor`` invocation."""
    return [
        _python(),
        _torch(),
        *_openpifpaf(),
        _pyav(),
        *_pose_weights(),
        _pose_runtime(),
        _model_weights(),
        _caches(),
    ]
