"""Pose backends: per-frame latency and people found on the example clip, at a few sizes.

    python benchmarks/pose.py [--video PATH] [--frames 12] [--yolo-sizes 640 960 1280]
                              [--openpifpaf-edges 0 513] [--device cpu]

Frames are spread evenly over the clip; each configuration runs one warm-up frame first, then
every frame one at a time (batch 1, as the streaming pipeline does). OpenPifpaf is timed with its
pretrained checkpoint when that is cached or downloadable; otherwise with the same architecture
built from scratch (random weights): the latency is then representative, the people count is not
(shown as "-"). The default run takes about a minute on two CPU cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def sample_frames(video: Path, count: int) -> list[np.ndarray]:
    """``count`` frames spread evenly over ``video``."""
    from mtvideo.video import open_video

    with open_video(video) as reader:
        total = reader.expected_frames()
        wanted = set(np.linspace(0, total - 1, count).round().astype(int).tolist())
        return [f.image for f in reader if f.index in wanted]


def time_estimator(estimator, frames: list[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """Seconds per frame and people per frame (after one warm-up call)."""
    estimator(frames[0])
    seconds, people = [], []
    for frame in frames:
        t0 = time.perf_counter()
        found = estimator(frame)
        seconds.append(time.perf_counter() - t0)
        people.append(len(found))
    return np.asarray(seconds), people


def scratch_openpifpaf_checkpoint(folder: Path) -> Path:
    """shufflenetv2k16 built from scratch with OpenPifpaf's factory, in its checkpoint format."""
    import torch

    from mtvideo.compat import import_openpifpaf

    openpifpaf = import_openpifpaf()
    from openpifpaf.plugins.coco import CocoKp

    net, epoch = openpifpaf.network.Factory(base_name="shufflenetv2k16").factory(
        head_metas=CocoKp().head_metas
    )
    path = folder / "shufflenetv2k16-scratch.pkl"
    torch.save({"model": net, "epoch": epoch}, path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", type=Path, default=REPO / "examples" / "campus_walk.mp4")
    parser.add_argument("--frames", type=int, default=12)
    parser.add_argument("--yolo-sizes", type=int, nargs="*", default=[640, 960, 1280])
    parser.add_argument(
        "--openpifpaf-edges",
        type=int,
        nargs="*",
        default=[0, 513],
        help="long edges for OpenPifpaf (0: native size)",
    )
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()

    from rich.console import Console
    from rich.table import Table

    from mtvideo.errors import MtvideoError
    from mtvideo.pose.openpifpaf_backend import OpenPifpafEstimator
    from mtvideo.pose.select import openpifpaf_unavailable
    from mtvideo.pose.yolo_backend import YoloPoseEstimator

    console = Console(width=110, soft_wrap=True)
    frames = sample_frames(args.video, args.frames)
    height, width = frames[0].shape[:2]
    rows = []
    for size in args.yolo_sizes:
        try:
            estimator = YoloPoseEstimator(device=args.device, imgsz=size)
        except MtvideoError as exc:
            console.print(f"[yellow]yolo unavailable:[/] {exc}")
            break
        rows.append(("yolo11n-pose", f"imgsz {size}", *time_estimator(estimator, frames)))

    reason = openpifpaf_unavailable(None) if args.openpifpaf_edges else None
    with tempfile.TemporaryDirectory() as tmp:
        if reason is None:
            checkpoint, label = "shufflenetv2k16", "openpifpaf k16"
        else:
            console.print(f"[yellow]OpenPifpaf pretrained weights unavailable:[/] {reason}")
            console.print("timing the same architecture with random weights instead")
            checkpoint, label = scratch_openpifpaf_checkpoint(Path(tmp)), "openpifpaf k16 (random)"
        for edge in args.openpifpaf_edges:
            estimator = OpenPifpafEstimator(checkpoint, device=args.device, long_edge=edge or None)
            size = f"long edge {edge}" if edge else f"native {width}×{height}"
            seconds, people = time_estimator(estimator, frames)
            rows.append((label, size, seconds, people if reason is None else None))

    table = Table(
        title=f"pose latency on {args.video.name} ({width}×{height}, {len(frames)} frames, "
        f"{args.device})"
    )
    for col in ("backend", "input size", "median s/frame", "p90 s/frame", "people/frame"):
        table.add_column(col, justify="right")
    for label, size, seconds, people in rows:
        counts = "-" if people is None else f"{np.mean(people):.1f} ({min(people)}–{max(people)})"
        table.add_row(
            label,
            size,
            f"{np.median(seconds):.3f}",
            f"{np.percentile(seconds, 90):.3f}",
            counts,
        )
    console.print(table)


if __name__ == "__main__":
    main()
