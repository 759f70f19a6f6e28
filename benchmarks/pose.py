"""Pose backends: per-frame latency and people found on the example clip, at a few sizes.

    python benchmarks/pose.py [--video PATH] [--frames 12] [--yolo-sizes 640 960 1280]
                              [--openpifpaf-edges 0 513] [--device cpu]
                              [--runtimes torch openvino onnxruntime] [--runtime-imgsz 1280]

Frames are spread evenly over the clip; each configuration runs one warm-up frame first, then
every frame one at a time (batch 1, as the streaming pipeline does). OpenPifpaf is timed with its
pretrained checkpoint when that is cached or downloadable; otherwise with the same architecture
built from scratch (random weights): the latency is then representative, the people count is not
(shown as "-"). The default run takes about a minute on two CPU cores.

The YOLO sizes run on PyTorch. ``--runtimes`` then compares the YOLO network's runtimes at
``--runtime-imgsz``: every frame goes through each runtime in turn (the order rotating from frame
to frame, so the drift of a shared machine hits all alike); the table gives the median wall and
CPU seconds per frame (CPU of the whole process, so a runtime's own threads count), their ratio to
PyTorch, and the agreement with PyTorch: the smallest box IoU of matched people and the largest
keypoint difference. A runtime's one-off export (into its cache) happens before the timing.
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


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - ix * iy
    return ix * iy / union if union > 0 else 0.0


def agreement(reference: list, found: list) -> tuple[float, float, int]:
    """Smallest best-match box IoU, largest keypoint difference (px) and the difference in the
    number of people, of ``found`` against ``reference`` (lists of people per frame)."""
    worst_iou, worst_kp, extra = 1.0, 0.0, 0
    for ref, got in zip(reference, found, strict=True):
        extra += abs(len(ref) - len(got))
        for person in ref:
            ious = [_iou(person.bbox, other.bbox) for other in got]
            if not ious:
                worst_iou = 0.0
                continue
            match = got[int(np.argmax(ious))]
            worst_iou = min(worst_iou, max(ious))
            diff = np.linalg.norm(person.keypoints[:, :2] - match.keypoints[:, :2], axis=1)
            worst_kp = max(worst_kp, float(diff.max()))
    return worst_iou, worst_kp, extra


def runtime_table(args, frames: list[np.ndarray], console) -> None:
    """The YOLO network on each runtime, frame by frame in rotating order."""
    from rich.table import Table

    from mtvideo.pose.yolo_backend import YoloPoseEstimator

    estimators = {}
    for name in args.runtimes:
        estimator = YoloPoseEstimator(device="cpu", imgsz=args.runtime_imgsz, runtime=name)
        estimator(frames[0])  # export or load the compiled model, warm up
        ran = estimator.describe()["runtime"]
        if ran != name:
            console.print(f"[yellow]{name} not timed: it fell back to {ran}[/]")
            continue
        estimators[name] = estimator
    wall = {name: [] for name in estimators}
    cpu = {name: [] for name in estimators}
    people = {name: [] for name in estimators}
    names = list(estimators)
    for i, frame in enumerate(frames):
        for name in names[i % len(names) :] + names[: i % len(names)]:
            c0, w0 = time.process_time(), time.perf_counter()
            people[name].append(estimators[name](frame))
            cpu[name].append(time.process_time() - c0)
            wall[name].append(time.perf_counter() - w0)
    height, width = frames[0].shape[:2]
    table = Table(
        title=f"YOLO11n-pose runtimes at imgsz {args.runtime_imgsz} on {width}×{height} "
        f"({len(frames)} frames, frame by frame in rotating order)"
    )
    cols = ("runtime", "median wall s", "median CPU s", "wall ÷ torch", "CPU ÷ torch")
    for col in (*cols, "min IoU", "max |Δ kp| px", "people ±"):
        table.add_column(col, justify="right")
    base = "torch" if "torch" in estimators else names[0]
    for name in names:
        w, c = np.median(wall[name]), np.median(cpu[name])
        iou, kp, extra = agreement(people[base], people[name])
        table.add_row(
            name,
            f"{w:.3f}",
            f"{c:.3f}",
            f"{w / np.median(wall[base]):.3f}",
            f"{c / np.median(cpu[base]):.3f}",
            f"{iou:.4f}",
            f"{kp:.1e}",
            str(extra),
        )
    console.print(table)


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
    parser.add_argument(
        "--runtimes", nargs="*", default=["torch", "openvino", "onnxruntime"], help="YOLO runtimes"
    )
    parser.add_argument("--runtime-imgsz", type=int, default=1280)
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
            estimator = YoloPoseEstimator(device=args.device, imgsz=size, runtime="torch")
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
    if args.runtimes:
        runtime_table(args, frames, console)


if __name__ == "__main__":
    main()
