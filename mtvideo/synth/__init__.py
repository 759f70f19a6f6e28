"""The synth stage: monocular training data from simulated people, real motion and cameras.

Main entry points: :func:`generate_dataset` (what ``mtvideo synth`` runs), :class:`SynthSettings`,
:class:`NoiseModel` (the calibrated detector model), and :func:`scene_windows` /
:func:`loso_folds` (true-position ETH/UCY windows for the leave-one-scene-out evaluation).
"""

from mtvideo.synth.detector_noise import NoiseModel
from mtvideo.synth.generate import SynthSettings, generate_batch, generate_dataset
from mtvideo.synth.trajectories import DEFAULT_SPLITS, loso_folds, scene_windows

__all__ = [
    "DEFAULT_SPLITS",
    "NoiseModel",
    "SynthSettings",
    "generate_batch",
    "generate_dataset",
    "loso_folds",
    "scene_windows",
]
