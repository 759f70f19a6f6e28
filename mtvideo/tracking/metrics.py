"""Tracking metrics with TrackEval's own metric classes (HOTA, CLEAR, Identity).

The sequence is prepared as TrackEval's MOTChallenge loader does for MOT15-style files: ground
truth rows whose 7th column ("consider") is 0 are dropped, the similarity is box IoU, and ids
are relabelled to be contiguous. No distractor-class preprocessing (MOT15 has no classes).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mtvideo.errors import InputError, ResourceError
from mtvideo.tracking.mot_io import MotRows, read_mot

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrackingScores:
    """HOTA, MOTA, IDF1 in percent and the number of identity switches."""

    hota: float
    mota: float
    idf1: float
    id_switches: int
    deta: float
    assa: float

    def as_dict(self) -> dict[str, float]:
        return {
            "HOTA": self.hota,
            "MOTA": self.mota,
            "IDF1": self.idf1,
            "IDSW": self.id_switches,
            "DetA": self.deta,
            "AssA": self.assa,
        }


def _import_trackeval():
    try:
        import trackeval  # noqa: F401
        from trackeval.datasets._base_dataset import _BaseDataset
        from trackeval.metrics import CLEAR, HOTA, Identity
    except ImportError as exc:
        raise ResourceError(
            "evaluating tracks needs TrackEval: pip install trackeval==1.3.0 "
            "(or install mtvideo with its dev extra)"
        ) from exc
    return HOTA, CLEAR, Identity, _BaseDataset._calculate_box_ious


def _relabel(per_frame: list[np.ndarray]) -> tuple[list[np.ndarray], int]:
    unique = np.unique(np.concatenate(per_frame)) if per_frame else np.zeros(0, np.int64)
    lookup = {int(u): i for i, u in enumerate(unique)}
    return [np.array([lookup[int(i)] for i in ids], dtype=int) for ids in per_frame], len(unique)


def sequence_data(gt: MotRows, tracks: MotRows, tracks_path: str | Path = "") -> dict:
    """TrackEval's per-sequence data dict for ``gt`` and ``tracks``."""
    _, _, _, box_ious = _import_trackeval()
    num_timesteps = max(gt.num_frames, tracks.num_frames)
    gt_slices, tr_slices = gt.frame_slices(), tracks.frame_slices()
    empty = slice(0, 0)
    gt_ids, tr_ids, sims = [], [], []
    for t in range(1, num_timesteps + 1):
        g = gt_slices.get(t, empty)
        r = tr_slices.get(t, empty)
        keep = gt.scores[g] != 0
        g_ids = gt.ids[g][keep]
        g_boxes = gt.boxes[g][keep]
        t_ids = tracks.ids[r]
        if len(np.unique(t_ids)) != len(t_ids):
            raise InputError(f"frame {t}: a track id appears twice in one frame", tracks_path)
        gt_ids.append(g_ids)
        tr_ids.append(t_ids)
        sims.append(box_ious(g_boxes.copy(), tracks.boxes[r].copy(), box_format="xywh"))
    gt_ids, num_gt_ids = _relabel(gt_ids)
    tr_ids, num_tr_ids = _relabel(tr_ids)
    return {
        "num_timesteps": num_timesteps,
        "num_gt_ids": num_gt_ids,
        "num_tracker_ids": num_tr_ids,
        "num_gt_dets": int(sum(len(i) for i in gt_ids)),
        "num_tracker_dets": int(sum(len(i) for i in tr_ids)),
        "gt_ids": gt_ids,
        "tracker_ids": tr_ids,
        "similarity_scores": sims,
    }


def evaluate(gt: MotRows, tracks: MotRows, tracks_path: str | Path = "") -> TrackingScores:
    """HOTA / MOTA / IDF1 / IDSW of ``tracks`` against ``gt`` (IoU 0.5 for CLEAR and ID)."""
    HOTA, CLEAR, Identity, _ = _import_trackeval()
    data = sequence_data(gt, tracks, tracks_path)
    quiet = {"PRINT_CONFIG": False}
    hota = HOTA().eval_sequence(data)
    clear = CLEAR(quiet).eval_sequence(data)
    ident = Identity(quiet).eval_sequence(data)
    return TrackingScores(
        hota=100.0 * float(np.mean(hota["HOTA"])),
        mota=100.0 * float(clear["MOTA"]),
        idf1=100.0 * float(ident["IDF1"]),
        id_switches=int(clear["IDSW"]),
        deta=100.0 * float(np.mean(hota["DetA"])),
        assa=100.0 * float(np.mean(hota["AssA"])),
    )


#: below this share of the ground truth's frames holding tracks, the scores get a warning
MIN_SHARED_FRAMES = 0.5


def shared_frames(gt: MotRows, tracks: MotRows) -> tuple[int, int]:
    """How many of the ground truth's frames also hold tracks, and how many frames it has."""
    gt_frames = np.unique(gt.frames)
    return int(np.isin(gt_frames, tracks.frames).sum()), len(gt_frames)


def evaluate_files(tracks_path: str | Path, gt_path: str | Path) -> TrackingScores:
    """:func:`evaluate` on two MOTChallenge files.

    Tracks and ground truth of different sequences (or frame numberings) score a meaningless
    HOTA of 0 or 50, so tracks that share no frame with the ground truth are refused and a small
    overlap is logged as a warning. An empty tracks file (a tracker that found nobody) is scored.
    """
    gt = read_mot(gt_path, "ground-truth", ordered=False)
    tracks = read_mot(tracks_path, "tracks", ordered=False, allow_empty=True)
    shared, total = shared_frames(gt, tracks)
    if len(tracks) and shared == 0:
        raise InputError(
            f"tracks and ground truth {gt_path} share no frame (tracks: frames "
            f"{tracks.frames.min()}-{tracks.frames.max()}, ground truth: "
            f"{gt.frames.min()}-{gt.frames.max()}); are they of the same sequence?",
            tracks_path,
        )
    if shared < MIN_SHARED_FRAMES * total:
        log.warning(
            "%s: tracks and ground truth share %d of %d frames (the others count as missed); "
            "are they of the same sequence?",
            tracks_path,
            shared,
            total,
        )
    return evaluate(gt, tracks, tracks_path)
