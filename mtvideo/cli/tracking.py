"""Commands of the tracking stage: ``track`` and ``evaluate-tracks``.

Every tracker option maps to one field of :class:`~mtvideo.tracking.TrackerConfig`, whose
defaults are the options' defaults.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from mtvideo.cli.console import console
from mtvideo.tracking.config import TrackerConfig

#: the options' defaults: TrackerConfig's, so the command and the Python API agree
_DEFAULT = TrackerConfig()
log = logging.getLogger(__name__)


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
    appearance: Annotated[
        bool, typer.Option(help="Appearance cost (needs --video).")
    ] = _DEFAULT.appearance,
    cmc: Annotated[
        bool, typer.Option(help="Camera-motion compensation (needs --video).")
    ] = _DEFAULT.cmc,
    adaptive_weighting: Annotated[
        bool, typer.Option(help="Adaptive weighting of the appearance cost.")
    ] = _DEFAULT.adaptive_weighting,
    det_thresh: Annotated[float, typer.Option(help="Track detections above this score.")] = (
        _DEFAULT.det_thresh
    ),
    max_age: Annotated[int, typer.Option(help="Frames a lost track is kept.")] = _DEFAULT.max_age,
    max_age_s: Annotated[
        float | None, typer.Option(help="Seconds a lost track is kept (overrides --max-age).")
    ] = _DEFAULT.max_age_s,
    min_hits: Annotated[int, typer.Option(help="Matches before a track is output.")] = (
        _DEFAULT.min_hits
    ),
    iou_threshold: Annotated[float, typer.Option(help="Minimum IoU of a match.")] = (
        _DEFAULT.iou_threshold
    ),
    delta_t: Annotated[
        int, typer.Option(help="Frames spanned by OCM's direction.")
    ] = _DEFAULT.delta_t,
    inertia: Annotated[
        float, typer.Option(help="Weight of OCM's direction term.")
    ] = _DEFAULT.inertia,
    oru: Annotated[
        bool, typer.Option(help="Re-update a found track (off: ablation).")
    ] = _DEFAULT.oru,
    ocr: Annotated[bool, typer.Option(help="Recovery round (off: ablation).")] = _DEFAULT.ocr,
    w_association_emb: Annotated[float, typer.Option(help="Weight of the appearance cost.")] = (
        _DEFAULT.w_association_emb
    ),
    alpha_fixed_emb: Annotated[
        float, typer.Option(help="Appearance EMA factor for a fully trusted detection.")
    ] = _DEFAULT.alpha_fixed_emb,
    aw_param: Annotated[float, typer.Option(help="Cap of adaptive weighting's difference.")] = (
        _DEFAULT.aw_param
    ),
    reid_model: Annotated[
        str | None, typer.Option(help="TorchScript ReID model instead of the colour descriptor.")
    ] = _DEFAULT.reid_model,
    overwrite: Annotated[bool, typer.Option(help="Replace an existing output file.")] = False,
) -> None:
    """Track MOTChallenge detections with Deep OC-SORT and write MOTChallenge tracks."""
    from mtvideo.tracking.run import track_file

    if video is None and (appearance or cmc):
        log.info("no --video: appearance and camera-motion compensation are off")
        appearance = cmc = False
    config = TrackerConfig(
        det_thresh=det_thresh,
        max_age=max_age,
        max_age_s=max_age_s,
        min_hits=min_hits,
        iou_threshold=iou_threshold,
        delta_t=delta_t,
        inertia=inertia,
        oru=oru,
        ocr=ocr,
        appearance=appearance,
        cmc=cmc,
        adaptive_weighting=adaptive_weighting,
        w_association_emb=w_association_emb,
        alpha_fixed_emb=alpha_fixed_emb,
        aw_param=aw_param,
        reid_model=reid_model,
    )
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
