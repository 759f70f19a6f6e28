"""The tracker's settings: one frozen dataclass, the single source of defaults."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`~mtvideo.tracking.DeepOCSort` (defaults: the official ones).

    Attributes:
        det_thresh: detections with a score above this are tracked (strictly, as officially).
        max_age: frames a lost track is kept before it is deleted.
        max_age_s: if set, overrides ``max_age`` as seconds (rounded to frames with the fps).
        min_hits: consecutive matches before a track is output (first output at birth + 3).
        iou_threshold: minimum IoU of an accepted match (quick path: strictly above it).
        delta_t: frames between the observations OCM measures a direction from.
        inertia: weight of OCM's direction-consistency term (0 switches OCM off).
        oru: observation-centric re-update (replay a lost track's gap when it is found again);
            off only for ablations.
        ocr: observation-centric recovery (second round against the last observations); off
            only for ablations.
        appearance: use the appearance cost (only on frames given with ``update``; it fixed
            every swap in synthetic meet-and-turn-back crossings and changed nothing on the
            example clip, see docs/tracking.md).
        cmc: compensate camera motion (only on frames given; about 10 ms a 768×576 frame,
            switch it off for a camera known to be static).
        adaptive_weighting: Deep OC-SORT's adaptive weighting of the appearance cost.
        w_association_emb: weight of the appearance cost.
        alpha_fixed_emb: appearance EMA factor of a fully trusted detection.
        aw_param: cap of the best-vs-second difference in adaptive weighting.
        reid_model: path of a TorchScript ReID model; None uses the colour descriptor.
        cmc_downscale: frames are shrunk by this factor before estimating camera motion.
        cmc_min_inliers: fewer RANSAC inliers than this means "no camera motion".
    """

    det_thresh: float = 0.6
    max_age: int = 30
    max_age_s: float | None = None
    min_hits: int = 3
    iou_threshold: float = 0.3
    delta_t: int = 3
    inertia: float = 0.2
    oru: bool = True
    ocr: bool = True
    appearance: bool = True
    cmc: bool = True
    adaptive_weighting: bool = True
    w_association_emb: float = 0.75
    alpha_fixed_emb: float = 0.95
    aw_param: float = 0.5
    reid_model: str | None = None
    cmc_downscale: float = 2.0
    cmc_min_inliers: int = 10

    def __post_init__(self) -> None:
        for f in fields(self):
            problem = _type_problem(getattr(self, f.name), str(f.type))
            if problem is None and f.name in _RANGES:
                ok, words = _RANGES[f.name]
                problem = None if ok(getattr(self, f.name)) else f"must be {words}"
            if problem is not None:
                raise ValueError(f"{f.name}={getattr(self, f.name)!r}: {problem}")

    def max_age_frames(self, fps: float) -> int:
        """``max_age`` in frames at ``fps`` (``max_age_s`` wins when set)."""
        if self.max_age_s is None:
            return self.max_age
        if not (fps > 0 and math.isfinite(fps)):
            raise ValueError(f"fps must be a positive number to use max_age_s, got {fps!r}")
        return round(self.max_age_s * fps)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


#: each numeric setting's valid range, as a test and in words
_RANGES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "det_thresh": (lambda v: 0.0 <= v < 1.0, "in [0, 1)"),
    "max_age": (lambda v: v >= 0, ">= 0 (frames)"),
    "max_age_s": (lambda v: v is None or v >= 0, ">= 0 (seconds) or null"),
    "min_hits": (lambda v: v >= 0, ">= 0"),
    "iou_threshold": (lambda v: 0.0 <= v <= 1.0, "in [0, 1]"),
    "delta_t": (lambda v: v >= 1, ">= 1 (frames)"),
    "inertia": (lambda v: v >= 0, ">= 0"),
    "w_association_emb": (lambda v: v >= 0, ">= 0"),
    "alpha_fixed_emb": (lambda v: 0.0 <= v <= 1.0, "in [0, 1]"),
    "aw_param": (lambda v: v >= 0, ">= 0"),
    "cmc_downscale": (lambda v: v >= 1.0, ">= 1"),
    "cmc_min_inliers": (lambda v: v >= 3, ">= 3"),
}


def _type_problem(value: Any, annotation: str) -> str | None:
    """What is wrong with ``value`` for a field annotated ``annotation`` (None: nothing). A
    setting given as text on the command line must not reach a comparison with a number."""
    if value is None:
        return None if "None" in annotation else "must not be null"
    kind = annotation.split("|")[0].strip()
    if kind == "bool":
        return None if isinstance(value, bool) else "must be true or false"
    if isinstance(value, bool):
        return f"must be {'an integer' if kind == 'int' else 'a number'}, not true/false"
    if kind == "int":
        return None if isinstance(value, int) else "must be an integer"
    if kind == "float":
        if not isinstance(value, int | float):
            return "must be a number"
        return None if math.isfinite(value) else "must be a finite number"
    if kind == "str":
        return None if isinstance(value, str) else "must be text"
    return None


def check_tracker_options(options: dict[str, Any]) -> None:
    """Refuse unknown or invalid settings of Deep OC-SORT in words (``ValueError`` whose text
    starts with the setting's name), as early as the settings are known."""
    names = TrackerConfig.field_names()
    unknown = sorted(set(options) - set(names))
    if unknown:
        known = ", ".join(names)
        raise ValueError(f"{unknown[0]}: deepocsort has no such setting (it has {known})")
    TrackerConfig(**options)
