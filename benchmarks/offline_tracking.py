"""Offline track completion on TUD-Campus and TUD-Stadtmitte: does it help, and each part alone?

    python benchmarks/offline_tracking.py

The official OC-SORT settings (det_thresh 0.6, max_age 30, min_hits 3, IoU 0.3, delta_t 3,
inertia 0.2; no appearance, no camera motion) on the real detections of ``../shared/data/mot``,
then :class:`~mtvideo.tracking.offline.OfflineCompletion` with its two parts on and off, scored
with TrackEval (HOTA, MOTA, IDF1 at IoU 0.5) against the ground truth. "online" is the tracker's
own output (what the regression test compares with the official code).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "mot"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte")
FPS = 25.0
VARIANTS = {
    "online": None,
    "complete only": (True, 0.0),
    "interpolate 1 s only": (False, 1.0),
    "complete + interpolate 1 s": (True, 1.0),
}


class _Frame:
    def __init__(self, index: int) -> None:
        self.index = index
        self.time_s = index / FPS
        self.image = None


def run(sequence: str, variant: tuple[bool, float] | None):
    from mtvideo.tracking.boxes import xywh_to_xyxy
    from mtvideo.tracking.mot_io import MotRows, read_mot
    from mtvideo.tracking.offline import OfflineCompletion
    from mtvideo.tracking.registry import create_tracker
    from mtvideo.tracking.types import Poses

    dets = read_mot(DATA / sequence / "det.txt", "detections")
    tracker = create_tracker(
        "deepocsort", FPS, det_thresh=0.6, appearance=False, cmc=False, adaptive_weighting=False
    )
    offline = None if variant is None else OfflineCompletion(tracker, FPS, 3, *variant)
    slices, empty = dets.frame_slices(), slice(0, 0)
    boxes = xywh_to_xyxy(dets.boxes)
    rows: list[tuple[int, int, np.ndarray]] = []
    released = []
    for f in range(1, dets.num_frames + 1):
        sl = slices.get(f, empty)
        n = sl.stop - sl.start
        poses = Poses(boxes[sl], dets.scores[sl], np.zeros((n, 17, 3)))
        if offline is None:
            t = tracker.update(poses, None)
            rows += [(f, int(i), b) for i, b in zip(t.ids, t.boxes, strict=True)]
        else:
            released += offline.push(_Frame(f), poses, None)
    if offline is not None:
        released += offline.flush()
        for r in released:
            rows += [(r.frame.index, int(i), b) for i, b in zip(r.ids, r.boxes, strict=True)]
    return MotRows.from_tracks(rows)


def main() -> None:
    from rich.console import Console
    from rich.table import Table

    from mtvideo.tracking.metrics import evaluate
    from mtvideo.tracking.mot_io import read_mot

    table = Table(title="Offline completion, official OC-SORT settings (TrackEval, IoU 0.5)")
    for col in ("sequence", "variant", "HOTA", "MOTA", "IDF1", "IDSW"):
        table.add_column(col, justify="left" if col in ("sequence", "variant") else "right")
    for sequence in SEQUENCES:
        gt = read_mot(DATA / sequence / "gt.txt", "ground-truth", ordered=False)
        for name, variant in VARIANTS.items():
            s = evaluate(gt, run(sequence, variant))
            table.add_row(
                sequence,
                name,
                f"{s.hota:.2f}",
                f"{s.mota:.2f}",
                f"{s.idf1:.2f}",
                str(s.id_switches),
            )
        table.add_section()
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
