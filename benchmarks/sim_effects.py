"""Switch simulated effects off, for the self-calibration's error budget
(``benchmarks/calibration.py --sim ... --switch-off EFFECT``).

Each switch changes what the simulator draws, not how many random numbers it draws, so a run
with an effect off sees the same cameras, walkers and noise otherwise, and its rows pair with the
plain run's by index:

- ``detector-noise``: keypoint positions exact (no position noise, skeleton jitter, outliers,
  left/right swaps or occluders; the confidences and detections as before);
- ``lean``: no forward trunk lean;
- ``children``: no children (adults of both sexes, their statures as drawn);
- ``stature``: everyone 1.70 m and no children;
- ``child-proportions``: children with adult body proportions (their statures as drawn).

The switches patch :mod:`mtvideo.synth` in the calling process (a worker of the benchmark's
pool); they are a measurement tool, not a simulator mode.
"""

from __future__ import annotations

import dataclasses

import numpy as np

EFFECTS = ("detector-noise", "lean", "children", "stature", "child-proportions")
#: the patches already made in this process (a worker runs many cameras)
_PATCHED: set[str] = set()


def quiet_noise():
    """The detector model without its position errors."""
    from mtvideo.synth.detector_noise import NoiseModel

    return NoiseModel(
        noise_rel=0.0,
        noise_abs_px=0.0,
        scale_jitter=0.0,
        shift_rel=0.0,
        outlier_prob=0.0,
        swap_prob=0.0,
        swap_prob_back=0.0,
        occluder_prob=0.0,
    )


def switch_off(effects: tuple[str, ...]) -> dict:
    """Patch the simulator for ``effects`` (names of :data:`EFFECTS`); returns the keyword
    arguments that :func:`mtvideo.synth.crowd.real_crowd` needs for the rest."""
    from mtvideo.synth import generate, skeleton

    unknown = set(effects) - set(EFFECTS)
    if unknown:
        raise ValueError(f"unknown simulated effects {sorted(unknown)}; known: {EFFECTS}")
    kwargs: dict = {}
    if "detector-noise" in effects:
        kwargs["noise"] = quiet_noise()
    if "children" in effects:
        kwargs["child_fraction"] = 0.0
    todo = set(effects) - _PATCHED
    _PATCHED.update(effects)
    if "lean" in todo:
        angles = generate.joint_angles

        def no_lean(*args, **kw):
            out = angles(*args, **kw)
            return dataclasses.replace(out, lean=np.zeros_like(out.lean))

        generate.joint_angles = no_lean
    if "stature" in todo:
        heights = generate.sample_heights

        def one_stature(rng, n, child_fraction=0.15):
            return np.full_like(heights(rng, n, 0.0), 1.70)

        generate.sample_heights = one_stature
    if "child-proportions" in todo:
        skeleton.CHILD_RATIOS = dict(skeleton.ADULT_RATIOS)
    return kwargs
