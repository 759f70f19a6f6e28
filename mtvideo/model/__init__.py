"""The model stage: MonoTransmotion (sequential BEV localization + trajectory prediction).

Inference::

    from mtvideo.model import load_model
    mt = load_model(None)            # shipped weights (or a checkpoint path)
    loc = mt.localize(keypoints_px, K, lengths)
    future_xy = mt.predict(obs_world_xy)

Training and evaluation: :func:`mtvideo.model.train.train`, :func:`mtvideo.model.evaluate.evaluate`
and the ``mtvideo train`` / ``mtvideo evaluate`` commands. Data format: :mod:`mtvideo.model.data`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mtvideo.lazy import lazy_getattr

if TYPE_CHECKING:
    from mtvideo.model.checkpoint import (
        build_model,
        import_official,
        load_checkpoint,
        load_model,
        save_checkpoint,
    )
    from mtvideo.model.data import TrajectoryData, read_dataset, write_dataset, write_shard
    from mtvideo.model.localizer import Localizer, LocalizerConfig
    from mtvideo.model.mt import Localization, MonoTransmotion
    from mtvideo.model.predictor import Predictor, PredictorConfig

#: imported on first use: the CLI builds the train options (mtvideo.model.settings) without torch
_WHERE = {
    "import_official": "checkpoint",
    "load_checkpoint": "checkpoint",
    "load_model": "checkpoint",
    "save_checkpoint": "checkpoint",
    "TrajectoryData": "data",
    "read_dataset": "data",
    "write_dataset": "data",
    "write_shard": "data",
    "Localizer": "localizer",
    "LocalizerConfig": "localizer",
    "Localization": "mt",
    "MonoTransmotion": "mt",
    "build_model": "checkpoint",
    "Predictor": "predictor",
    "PredictorConfig": "predictor",
}
__all__ = [
    "Localization",
    "Localizer",
    "LocalizerConfig",
    "MonoTransmotion",
    "Predictor",
    "PredictorConfig",
    "TrajectoryData",
    "build_model",
    "import_official",
    "load_checkpoint",
    "load_model",
    "read_dataset",
    "save_checkpoint",
    "write_dataset",
    "write_shard",
]


__getattr__ = lazy_getattr(__name__, _WHERE)
