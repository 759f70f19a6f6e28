"""Checkpoints: save/load with config and provenance, and import of the released state_dicts.

A checkpoint is a ``torch.save`` dict (loadable with ``weights_only=True``)::

    {"format": "mtvideo-monotransmotion", "version": 1,
     "localizer": {"kind", "config", "state_dict"}, "predictor": {"kind", "config", "state_dict"},
     "history": [per training stage: stage, settings, data provenance, best epoch and metric],
     "versions": {...}, "created": ISO time,
     "backend_localizers": {backend: {"kind", "config", "state_dict", "history"}}  # optional}

``backend_localizers`` holds a localizer trained for one pose backend's keypoints, used instead
of ``localizer`` when that backend made the keypoints (:func:`load_model` ``backend=``): the
detectors place keypoints differently, and a localizer fine-tuned on real OpenPifpaf keypoints
(KITTI) does worse on YOLO's than the one before it (docs/model.md).

The released MonoTransmotion files (``best_loc_model.pth``, ``best_traj_model.pth``) are plain
state_dicts with the released module names and some unused modules; :func:`import_official`
maps them onto our modules.
"""

from __future__ import annotations

import datetime as _dt
import logging
import re
from dataclasses import fields
from importlib import resources
from pathlib import Path

import torch

from mtvideo.errors import InputError, ResourceError
from mtvideo.io_utils import atomic_path
from mtvideo.model.kinds import PARTS
from mtvideo.model.localizer import LocalizerConfig
from mtvideo.model.mt import MonoTransmotion
from mtvideo.model.predictor import PredictorConfig

log = logging.getLogger(__name__)

FORMAT = "mtvideo-monotransmotion"
VERSION = 1
DEFAULT_WEIGHTS = "monotransmotion.pt"


def _config(part: str, kind: str, config):
    cls = PARTS[part][kind].config
    if config is None:
        return cls()
    if isinstance(config, cls):
        return config
    known = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in dict(config).items() if k in known})


def make_module(part: str, kind: str, config=None):
    """Instantiate the ``part`` ("localizer"/"predictor") of ``kind`` with its config."""
    registry = PARTS[part]
    if kind not in registry:
        raise InputError(f"unknown {part} kind {kind!r}; use one of {', '.join(registry)}")
    return registry[kind].module(_config(part, kind, config))


def build_model(
    localizer: str = "transformer",
    predictor: str = "transformer",
    localizer_config=None,
    predictor_config=None,
) -> MonoTransmotion:
    """A fresh (untrained) model from kinds and configs (dataclass or dict)."""
    return MonoTransmotion(
        make_module("localizer", localizer, localizer_config),
        make_module("predictor", predictor, predictor_config),
    )


def _versions() -> dict:
    import mtvideo

    return {"mtvideo": str(mtvideo.__version__), "torch": str(torch.__version__)}


def checkpoint_payload(model, history: list[dict] | None = None) -> dict:
    def part(module, kind):
        sd = {k: v.detach().cpu().clone() for k, v in module.state_dict().items()}
        return {"kind": kind, "config": module.config.to_dict(), "state_dict": sd}

    return {
        "format": FORMAT,
        "version": VERSION,
        "localizer": part(model.localizer, model.localizer_kind),
        "predictor": part(model.predictor, model.predictor_kind),
        "time_base": {
            "step_s": float(model.step_s),
            "obs_len": int(model.obs_len),
            "pred_len": int(model.pred_len),
        },
        "history": list(history or []),
        "versions": _versions(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def save_checkpoint(path: str | Path, model, history: list[dict] | None = None) -> Path:
    """Write a checkpoint atomically (a temporary file renamed when complete)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError("the output folder does not exist", path.parent)
    with atomic_path(path) as tmp:
        torch.save(checkpoint_payload(model, history), tmp)
    return path


def localizer_spec(payload: dict, backend: str | None) -> tuple[dict, str]:
    """The localizer entry of ``payload`` for keypoints of ``backend`` and its name: the
    backend's own when the checkpoint has one, else the default ``localizer``."""
    own = (payload.get("backend_localizers") or {}).get(backend) if backend else None
    if own is not None:
        return own, backend
    return payload["localizer"], "default"


def model_from_payload(
    payload: dict, where: str | Path = "<checkpoint>", backend: str | None = None
):
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise InputError(
            "not an mtvideo checkpoint (no 'format' key); released MonoTransmotion state_dicts "
            "are imported with mtvideo.model.import_official",
            where,
        )
    if int(payload.get("version", 0)) > VERSION:
        raise InputError(f"checkpoint version {payload['version']} is newer than {VERSION}", where)
    mods = []
    loc_spec, loc_name = localizer_spec(payload, backend)
    for part in ("localizer", "predictor"):
        spec = loc_spec if part == "localizer" else payload[part]
        module = make_module(part, spec["kind"], spec["config"])
        try:
            module.load_state_dict(spec["state_dict"])
        except RuntimeError as exc:
            msg = str(exc).splitlines()[0]
            raise InputError(f"{part} weights do not fit its config: {msg}", where) from exc
        mods.append(module)
    model = MonoTransmotion(*mods)
    model.metadata = {"localizer": loc_name}
    base = payload.get("time_base")
    if base is not None:
        want = {"obs_len": model.obs_len, "pred_len": model.pred_len}
        got = {k: base.get(k) for k in want}
        step = base.get("step_s")
        if got != want or not (isinstance(step, int | float) and step > 0):
            raise InputError(
                f"time_base {base} does not fit the predictor (obs_len {model.obs_len}, "
                f"pred_len {model.pred_len}) or has no step_s > 0",
                where,
            )
        model.step_s = float(step)
    return model


def load_checkpoint(path: str | Path, device: str = "cpu", backend: str | None = None):
    """Load a checkpoint -> (model in eval mode, payload without the weights); the localizer is
    ``backend``'s own when the checkpoint has one (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such checkpoint file", path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a corrupt file
        raise InputError(f"cannot read the checkpoint ({type(exc).__name__})", path) from exc
    model = model_from_payload(payload, path, backend).to(device).eval()
    skip = ("localizer", "predictor", "backend_localizers")
    info = {k: v for k, v in payload.items() if k not in skip}
    info["localizer"] = {k: v for k, v in payload["localizer"].items() if k != "state_dict"}
    info["backend_localizers"] = {
        name: {k: v for k, v in spec.items() if k != "state_dict"}
        for name, spec in (payload.get("backend_localizers") or {}).items()
    }
    info["predictor"] = {k: v for k, v in payload["predictor"].items() if k != "state_dict"}
    return model, info


def default_weights_path() -> Path | None:
    """The shipped weights (``mtvideo/weights/monotransmotion.pt``) if installed."""
    try:
        p = resources.files("mtvideo").joinpath("weights", DEFAULT_WEIGHTS)
    except ModuleNotFoundError:
        return None
    return Path(str(p)) if p.is_file() else None


def load_model(
    path: str | Path | None = None,
    device: str = "cpu",
    precision: str = "fp32",
    backend: str | None = None,
):
    """The model for inference: a checkpoint path, or None for the shipped default weights.

    ``backend``: the pose backend whose keypoints the model will see; its own localizer is used
    when the checkpoint has one. ``precision="bf16"`` trades a little accuracy for speed (see
    :meth:`~mtvideo.model.mt.MonoTransmotion.set_precision`)."""
    if path is None:
        found = default_weights_path()
        if found is None:
            raise ResourceError(
                f"no shipped MonoTransmotion weights (mtvideo/weights/{DEFAULT_WEIGHTS} is not "
                "installed yet); train one with `mtvideo train` and pass the checkpoint's path"
            )
        path = found
    return load_checkpoint(path, device, backend)[0].set_precision(precision)


# -- the released state_dicts ---------------------------------------------------------------

OFFICIAL_LOCALIZER_RENAMES = (
    (r"^fc_in_traj\.", "embed."),
    (r"^double_id_encoder\.learned_encoding\.weight$", "time_embedding.weight"),
    (r"^local_former\.layers\.", "encoder.layers."),
    (r"^regression_head\.", "head."),
)
OFFICIAL_LOCALIZER_UNUSED = (r"^fc_out_traj\.",)
OFFICIAL_PREDICTOR_RENAMES = (
    (r"^fc_in_traj\.", "embed."),
    (r"^fc_out_traj\.", "out."),
    (r"^double_id_encoder\.learned_encoding\.weight$", "time_embedding.weight"),
    (r"^double_id_encoder\.person_encoding\.weight$", "agent_embedding.weight"),
    (r"^local_former\.layers\.", "local_encoder.layers."),
    (r"^global_former\.layers\.", "global_encoder.layers."),
)
OFFICIAL_PREDICTOR_UNUSED = (
    r"^id_encoder\.",
    r"^fc_in_(3dbb|2dbb|3dpose|2dpose)\.",
    r"^(bb3d|bb2d|pose3d|pose2d)_encoder\.",
    r"^scale$",
)


def _plain_state_dict(obj, where) -> dict:
    if isinstance(obj, str | Path):
        where = obj
        try:
            obj = torch.load(obj, map_location="cpu", weights_only=True)
        except FileNotFoundError as exc:
            raise InputError("no such file", obj) from exc
        except Exception as exc:
            raise InputError(f"cannot read the state_dict ({type(exc).__name__})", obj) from exc
    if isinstance(obj, dict) and isinstance(obj.get("model"), dict):
        obj = obj["model"]  # the released save_checkpoint() wrapper
    if not isinstance(obj, dict):
        raise InputError("expected a state_dict (a dict of tensors)", where)
    return {re.sub(r"^module\.", "", k): v for k, v in obj.items()}


def _rename(sd: dict, renames, unused, where) -> dict:
    out, unknown = {}, []
    for key, value in sd.items():
        if any(re.search(p, key) for p in unused):
            continue
        for pattern, repl in renames:
            if re.search(pattern, key):
                out[re.sub(pattern, repl, key)] = value
                break
        else:
            unknown.append(key)
    if unknown:
        raise InputError(
            f"unexpected keys for a released MonoTransmotion model: {unknown[:5]}", where
        )
    return out


def _count_layers(sd: dict, prefix: str) -> int:
    idx = {int(m.group(1)) for k in sd if (m := re.match(rf"^{prefix}\.layers\.(\d+)\.", k))}
    return max(idx) + 1 if idx else 0


def official_localizer(sd, n_heads: int = 2, causal: bool = True):
    """Released localization state_dict (or its path) -> our :class:`Localizer`."""
    from mtvideo.model.localizer import Localizer

    where = sd if isinstance(sd, str | Path) else "<localizer state_dict>"
    ours = _rename(
        _plain_state_dict(sd, where), OFFICIAL_LOCALIZER_RENAMES, OFFICIAL_LOCALIZER_UNUSED, where
    )
    try:
        cfg = LocalizerConfig(
            seq_len=ours["time_embedding.weight"].shape[0],
            d_model=ours["embed.weight"].shape[0],
            n_heads=n_heads,
            n_layers=_count_layers(ours, "encoder"),
            dim_feedforward=ours["encoder.layers.0.linear1.weight"].shape[0],
            head_hidden=ours["head.0.weight"].shape[0],
            causal=causal,
            zero_missing=False,  # the released inputs keep whatever the detector wrote
        )
    except KeyError as exc:
        raise InputError(f"missing key for {exc.args[0]!r}", where) from exc
    module = Localizer(cfg)
    _load(module, ours, where)
    return module


def official_predictor(sd, n_heads: int = 4, obs_len: int = 4):
    """Released trajectory state_dict (or its path) -> our :class:`Predictor`."""
    from mtvideo.model.predictor import Predictor

    where = sd if isinstance(sd, str | Path) else "<predictor state_dict>"
    ours = _rename(
        _plain_state_dict(sd, where), OFFICIAL_PREDICTOR_RENAMES, OFFICIAL_PREDICTOR_UNUSED, where
    )
    try:
        ours["agent_embedding.weight"] = ours["agent_embedding.weight"][:1]  # agent 0 only
        seq = ours["time_embedding.weight"].shape[0]
        cfg = PredictorConfig(
            obs_len=obs_len,
            pred_len=seq - obs_len,
            d_model=ours["embed.weight"].shape[0],
            n_heads=n_heads,
            n_local_layers=_count_layers(ours, "local_encoder"),
            n_global_layers=_count_layers(ours, "global_encoder"),
            dim_feedforward=ours["local_encoder.layers.0.linear1.weight"].shape[0],
        )
    except KeyError as exc:
        raise InputError(f"missing key for {exc.args[0]!r}", where) from exc
    module = Predictor(cfg)
    _load(module, ours, where)
    return module


def _load(module, sd, where) -> None:
    try:
        module.load_state_dict(sd)
    except RuntimeError as exc:
        raise InputError(f"weights do not fit: {str(exc).splitlines()[0]}", where) from exc


def import_official(localizer_sd, predictor_sd, causal: bool = True):
    """The released pair of state_dicts (dicts or paths) -> :class:`MonoTransmotion` (eval)."""
    return MonoTransmotion(
        official_localizer(localizer_sd, causal=causal), official_predictor(predictor_sd)
    ).eval()
