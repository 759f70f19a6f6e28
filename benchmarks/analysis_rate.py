"""The analysis rate checked away from the example clip: tracking on real 25 fps detections.

    python benchmarks/analysis_rate.py [--rates 25,12.5,8.33,7,6.25,5,3.5,2.5]

``--analysis-fps`` (default 7, ``pipeline/settings.DEFAULT_ANALYSIS_FPS``) was chosen on the
example clip (docs/analysis_rate.md), which is a final check only. This runs the pipeline's
tracker as ``process`` builds it (Deep OC-SORT with the offline completion and 1 s gap filling;
no appearance cue and no camera-motion compensation, since only boxes are given) on the real
detections of TUD-Campus and TUD-Stadtmitte (``../shared/data/mot``, 25 fps, 640x480), keeping
the frames the pipeline's :class:`~mtvideo.pipeline.process.AnalysisClock` would analyse at each
rate, and scores them with TrackEval against the ground truth of the same frames. Each rate is
run at every phase of its grid against the 25 fps frames (the first 0, 1, ... frames cut) and
the table gives the means: these sequences are short (71 and 179 frames), and which frames a
coarse grid hits moves the scores by several points. Detection
threshold 0.6: these detections come with their own score scale (the official OC-SORT setting for
them, as ``benchmarks/offline_tracking.py``).

The two sequences bracket how fast people cross the image, the quantity a rate has to keep up
with (measured from the ground truth: each person's sideways box-centre speed in their own box
heights per second, median over people): TUD-Stadtmitte 0.29 (people 155 px tall, median),
TUD-Campus 0.77 (185 px, people crossing close to the camera). The example clip's people move
0.06 heights a second (80 px tall, walking mostly along the view).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "mot"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte")
FPS = 25.0
DET_THRESH = 0.6


class _Frame:
    """The little of a video frame the offline completion reads."""

    def __init__(self, index: int) -> None:
        self.index = index
        self.time_s = (index - 1) / FPS
        self.image = None


def analysed_frames(num_frames: int, rate: float, offset: int = 0) -> list[int]:
    """The 1-based frame numbers the pipeline analyses at ``rate`` in a 25 fps video whose
    first ``offset`` frames are cut (so that the grid falls on other frames)."""
    from mtvideo.pipeline.process import AnalysisClock

    clock = AnalysisClock(FPS, rate)
    return [f for f in range(1 + offset, num_frames + 1) if clock.take((f - 1) / FPS)]


def phases(rate: float) -> range:
    """Every offset of the analysis grid against the 25 fps frames: short sequences score
    differently depending on which frames the grid happens to hit."""
    return range(1 if rate >= FPS else math.ceil(FPS / rate))


def track(sequence: str, frames: list[int], fps: float):
    """Tracks (MOTChallenge rows) of the pipeline's tracker over ``frames`` of ``sequence``."""
    from mtvideo.pipeline.settings import TrackerSettings
    from mtvideo.tracking.boxes import xywh_to_xyxy
    from mtvideo.tracking.mot_io import MotRows, read_mot
    from mtvideo.tracking.offline import OfflineCompletion
    from mtvideo.tracking.registry import create_tracker
    from mtvideo.tracking.types import Poses

    defaults = TrackerSettings()
    dets = read_mot(DATA / sequence / "det.txt", "detections")
    tracker = create_tracker(defaults.name, fps, det_thresh=DET_THRESH, appearance=False, cmc=False)
    offline = OfflineCompletion(
        tracker, fps, tracker.min_hits, defaults.complete_tracks, defaults.interpolate_gap_s
    )
    slices, empty = dets.frame_slices(), slice(0, 0)
    boxes = xywh_to_xyxy(dets.boxes)
    released = []
    for f in frames:
        sl = slices.get(f, empty)
        n = sl.stop - sl.start
        poses = Poses(boxes[sl], dets.scores[sl], np.zeros((n, 17, 3)))
        released += offline.push(_Frame(f), poses, None)
    released += offline.flush()
    rows = [
        (r.frame.index, int(i), b) for r in released for i, b in zip(r.ids, r.boxes, strict=True)
    ]
    return MotRows.from_tracks(rows)


def keep_frames(rows, frames: list[int]):
    """``rows`` restricted to ``frames``."""
    from mtvideo.tracking.mot_io import MotRows

    keep = np.isin(rows.frames, frames)
    return MotRows(rows.frames[keep], rows.ids[keep], rows.boxes[keep], rows.scores[keep])


def recall(gt, tracks) -> float:
    """Share of ground-truth boxes that a track box overlaps at IoU >= 0.5 in the same frame."""
    from mtvideo.tracking.boxes import iou_matrix, xywh_to_xyxy

    hit = 0
    for f in np.unique(gt.frames):
        g, t = gt.frames == f, tracks.frames == f
        if t.any():
            iou = iou_matrix(xywh_to_xyxy(gt.boxes[g]), xywh_to_xyxy(tracks.boxes[t]))
            hit += int((iou.max(axis=1) >= 0.5).sum())
    return hit / max(len(gt), 1)


def main() -> None:
    from rich.console import Console
    from rich.table import Table

    from mtvideo.tracking.metrics import evaluate
    from mtvideo.tracking.mot_io import read_mot

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", default="25,12.5,8.33,7,6.25,5,3.5,2.5")
    args = ap.parse_args()
    rates = [float(r) for r in args.rates.split(",")]

    table = Table(
        title="Tracking against the analysis rate, TUD (25 fps, real detections; means over phases)"
    )
    for col in ("sequence", "rate (fps)", "phases", "frames", "HOTA", "IDF1", "IDSW", "recall"):
        table.add_column(col, justify="left" if col == "sequence" else "right")
    for sequence in SEQUENCES:
        gt_all = read_mot(DATA / sequence / "gt.txt", "ground-truth", ordered=False)
        n = int(read_mot(DATA / sequence / "det.txt", "detections").num_frames)
        for rate in rates:
            fps = FPS if rate >= FPS else rate
            scores = []
            for offset in phases(rate):
                frames = analysed_frames(n, rate, offset)
                gt = keep_frames(gt_all, frames)
                tracks = keep_frames(track(sequence, frames, fps), frames)
                s = evaluate(gt, tracks)
                scores.append((len(frames), s.hota, s.idf1, s.id_switches, recall(gt, tracks)))
            mean = np.mean(scores, axis=0)
            table.add_row(
                sequence,
                f"{rate:g}",
                str(len(scores)),
                f"{mean[0]:.0f}",
                f"{mean[1]:.2f}",
                f"{mean[2]:.2f}",
                f"{mean[3]:.1f}",
                f"{mean[4]:.3f}",
            )
        table.add_section()
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
