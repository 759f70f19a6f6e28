"""The model's architectures by name: the one table that builds modules and reads checkpoints.

A checkpoint stores each part's ``kind`` and config; this table maps that name to the module
class and its config class, and back from a module to its name, so the two cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

from torch import nn

from mtvideo.model.baselines import (
    ConstantVelocity,
    KalmanPredictor,
    MonoLocoConfig,
    MonoLocoMLP,
    RuleConfig,
)
from mtvideo.model.localizer import Localizer, LocalizerConfig
from mtvideo.model.predictor import Predictor, PredictorConfig


@dataclass(frozen=True)
class Kind:
    """One architecture: the module class and the config class it is built from."""

    module: type[nn.Module]
    config: type


LOCALIZERS: dict[str, Kind] = {
    "transformer": Kind(Localizer, LocalizerConfig),
    "monoloco": Kind(MonoLocoMLP, MonoLocoConfig),
}
PREDICTORS: dict[str, Kind] = {
    "transformer": Kind(Predictor, PredictorConfig),
    "cv": Kind(ConstantVelocity, RuleConfig),
    "kalman": Kind(KalmanPredictor, RuleConfig),
}
PARTS: dict[str, dict[str, Kind]] = {"localizer": LOCALIZERS, "predictor": PREDICTORS}


def kind_of(part: str, module: nn.Module) -> str:
    """The registered name of ``module`` as the ``part`` ("localizer"/"predictor")."""
    return next(k for k, kind in PARTS[part].items() if isinstance(module, kind.module))
