"""The tracker's settings: one frozen dataclass, the single source of defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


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
        checks = {
            "det_thresh": 0.0 <= self.det_thresh < 1.0,
            "max_age": self.max_age >= 0,
            "max_age_s": self.max_age_s is None or self.max_age_s >= 0,
            "min_hits": self.min_hits >= 0,
            "iou_threshold": 0.0 <= self.iou_threshold <= 1.0,
            "delta_t": self.delta_t >= 1,
            "inertia": self.inertia >= 0,
            "w_association_emb": self.w_association_emb >= 0,
            "alpha_fixed_emb": 0.0 <= self.alpha_fixed_emb <= 1.0,
            "aw_param": self.aw_param >= 0,
            "cmc_downscale": self.cmc_downscale >= 1.0,
            "cmc_min_inliers": self.cmc_min_inliers >= 3,
        }
        bad = [name for name, ok in checks.items() if not ok]
        if bad:
            values = ", ".join(f"{n}={getattr(self, n)!r}" for n in bad)
            raise ValueError(f"TrackerConfig: invalid value(s): {values}")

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
