"""The ``train`` commands' hyperparameter options, declared once for the three stages.

Each stage exposes some fields of :class:`~mtvideo.model.settings.TrainSettings`; the option's
type comes from that field, its default from the stage's
:data:`~mtvideo.model.settings.STAGE_DEFAULTS`, its help and bounds from :data:`OPTIONS`. A
command decorated with :func:`train_options` takes ``settings: TrainSettings`` and gets the
stage's defaults with the given options applied.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from typing import Any

from mtvideo.cli.dataclass_options import options_from


class Target(StrEnum):
    estimated = "estimated"
    truth = "truth"


#: help and bounds of each field's option ("type" where the option is not the field's own type)
OPTIONS: dict[str, dict[str, Any]] = {
    "epochs": {"min": 1},
    "batch_size": {"min": 1},
    "lr": {"help": "Adam learning rate."},
    "lr_localizer": {"help": "Localizer learning rate."},
    "w_loc": {"help": "Weight of the localization loss."},
    "w_traj": {"help": "Weight of the prediction loss."},
    "lambda_dir": {"help": "Weight of L_dir."},
    "min_displacement": {"help": "L_dir ignores true steps shorter than this (m)."},
    "target": {"type": Target, "help": "Future the predictor learns."},
    "clean_fraction": {
        "min": 0.0,
        "max": 1.0,
        "help": "Share of each batch fed the true observed track instead.",
    },
    "keypoint_rule": {
        "help": "Pose backends (or thresholds), comma-separated, whose keypoint rule the "
        "training applies: each sequence draws one; keypoints under its threshold are zeroed, "
        "as `mtvideo process` does. Empty: the keypoints as stored.",
    },
    "occlude_fraction": {
        "min": 0.0,
        "max": 1.0,
        "help": "Share of training sequences whose lower body is hidden over a random run of "
        "steps (keypoints below a random line across the skeleton made missing).",
    },
    "sparse_fraction": {
        "min": 0.0,
        "max": 1.0,
        "help": "Share of training sequences cut to their 1-8 most confident keypoints, as "
        "the confidence rule leaves a faint person.",
    },
    "max_grad_norm": {},
    "seed": {},
}
#: the fields each stage exposes, in --help order
STAGE_FIELDS: dict[str, tuple[str, ...]] = {
    "localizer": (
        "epochs",
        "batch_size",
        "lr",
        "lambda_dir",
        "min_displacement",
        "keypoint_rule",
        "occlude_fraction",
        "sparse_fraction",
        "max_grad_norm",
        "seed",
    ),
    "predictor": (
        "epochs",
        "batch_size",
        "lr",
        "target",
        "clean_fraction",
        "max_grad_norm",
        "seed",
    ),
    "joint": (
        "epochs",
        "batch_size",
        "lr",
        "lr_localizer",
        "w_loc",
        "w_traj",
        "lambda_dir",
        "clean_fraction",
        "keypoint_rule",
        "occlude_fraction",
        "sparse_fraction",
        "max_grad_norm",
        "seed",
    ),
}
#: a stage whose option means something else there
HELP_OVERRIDES = {("joint", "lr"): "Predictor learning rate."}


def train_options(stage: str) -> Callable[[Callable], Callable]:
    """Replace a command's ``settings`` parameter by the stage's options (see module doc)."""
    from mtvideo.model.settings import STAGE_DEFAULTS

    specs = {}
    for name in STAGE_FIELDS[stage]:
        specs[name] = dict(OPTIONS[name])
        if (stage, name) in HELP_OVERRIDES:
            specs[name]["help"] = HELP_OVERRIDES[(stage, name)]
    return options_from(STAGE_DEFAULTS[stage], specs, "settings")
