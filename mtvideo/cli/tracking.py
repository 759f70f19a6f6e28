"""Commands of the tracking stage: ``track`` and ``evaluate-tracks``.

Every tracker option maps to one field of :class:`~mtvideo.tracking.TrackerConfig`, whose
defaults are the options' defaults.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from mtvideo.cli.console import console
from mtvideo.cli.dataclass_options import options_from
from mtvideo.tracking.config import TrackerConfig

#: the ``track`` command's tracker options, in --help order: one per TrackerConfig field, which
#: gives the type and the default (so the command and the Python API agree)
TRACKER_OPTIONS: dict[str, dict] = {
    "appearance": {"help": "Appearance cost (needs --video)."},
    "cmc": {"help": "Camera-motion compensation (needs --video)."},
    "adaptive_weighting": {"help": "Adaptive weighting of the appearance cost."},
    "det_thresh": {"help": "Track detections above this score."},
    "max_age": {"help": "Frames a lost track is kept."},
    "max_age_s": {"help": "Seconds a lost track is kept (overrides --max-age)."},
    "min_hits": {"help": "Matches before a track is output."},
    "iou_threshold": {"help": "Minimum IoU of a match."},
    "delta_t": {"help": "Frames spanned by OCM's direction."},
    "inertia": {"help": "Weight of OCM's direction term."},
    "oru": {"help": "Re-update a found track (off: ablation)."},
    "ocr": {"help": "Recovery round (off: ablation)."},
    "w_association_emb": {"help": "Weight of the appearance cost."},
    "alpha_fixed_emb": {"help": "Appearance EMA factor for a fully trusted detection."},
    "aw_param": {"help": "Cap of adaptive weighting's difference."},
    "reid_model": {"help": "TorchScript ReID model instead of the colour descriptor."},
}
log = logging.getLogger(__name__)


@options_from(TrackerConfig(), TRACKER_OPTIONS, "config")
def track(
    detections: Annotated[
        Path, typer.Argument(help="MOTChallenge detections (frame, id, left, top, w, h, score).")
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="MOTChallenge tracks to write.")],
    video: Annotated[
        Path | None, typer.Option(help="The video, for appearance and camera motion.")
    ] = None,
    fps: Annotated[
        float | None, typer.Option(help="Frame rate (default: the video's, else 25).")
    ] = None,
    config: TrackerConfig | None = None,  # the tracker's options (TRACKER_OPTIONS)
    overwrite: Annotated[bool, typer.Option(help="Replace an existing output file.")] = False,
) -> None:
    """Track MOTChallenge detections with Deep OC-SORT and write MOTChallenge tracks."""
    from mtvideo.tracking.run import track_file

    if video is None and (config.appearance or config.cmc):
        log.info("no --video: appearance and camera-motion compensation are off")
        config = replace(config, appearance=False, cmc=False)
    summary = track_file(detections, output, config, video=video, fps=fps, overwrite=overwrite)
    table = Table(title=f"tracks → {output}", title_justify="left", box=box.SIMPLE)
    for name in ("frames", "detections", "output rows", "tracks", "seconds", "frames/s"):
        table.add_column(name, justify="right")
    rate = summary.frames / summary.seconds if summary.seconds > 0 else float("inf")
    table.add_row(
        str(summary.frames),
        str(summary.detections),
        str(summary.rows),
        str(summary.tracks),
        f"{summary.seconds:.3f}",
        f"{rate:.0f}",
    )
    console.print(table)


def evaluate_tracks(
    tracks: Annotated[Path, typer.Argument(help="MOTChallenge tracks.")],
    ground_truth: Annotated[Path, typer.Argument(help="MOTChallenge ground truth (gt.txt).")],
) -> None:
    """HOTA, MOTA, IDF1 and ID switches of tracks against ground truth (TrackEval)."""
    from mtvideo.tracking.metrics import evaluate_files

    scores = evaluate_files(tracks, ground_truth)
    table = Table(title=str(tracks), title_justify="left", box=box.SIMPLE)
    for name in ("HOTA", "MOTA", "IDF1", "IDSW", "DetA", "AssA"):
        table.add_column(name, justify="right")
    table.add_row(
        f"{scores.hota:.2f}",
        f"{scores.mota:.2f}",
        f"{scores.idf1:.2f}",
        str(scores.id_switches),
        f"{scores.deta:.2f}",
        f"{scores.assa:.2f}",
    )
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add this stage's commands to ``app``."""
    app.command("track")(track)
    app.command("evaluate-tracks")(evaluate_tracks)
