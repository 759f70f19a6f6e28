"""End-to-end cost of ``mtvideo process`` on the CPU, stage by stage.

    python benchmarks/process.py [--video PATH] [--camera FILE] [--pose yolo] [--rounds 2]

Runs the pose network alone over the clip (the floor no pipeline can beat), then the whole job,
``--rounds`` times in turn, and keeps each one's fastest round: the speed of this shared VM drifts
by 20 % from minute to minute, which a single pair of runs mistakes for pipeline cost. Prints each
stage's time per frame (decode, render and write run in background threads, so they overlap the
pose network), end-to-end frames/s and the share of the total that is not the pose network,
measured two ways: against the pose network run alone, and inside the same run (end to end minus
the pose stage). Target: under 15 %.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", type=Path, default=REPO / "examples" / "campus_walk.mp4")
    parser.add_argument(
        "--camera", type=Path, default=REPO / "examples" / "campus_walk.camera.json"
    )
    parser.add_argument("--pose", default="yolo")
    parser.add_argument("--end", type=float, default=None, help="only the first seconds")
    parser.add_argument("--rounds", type=int, default=2, help="alternating runs of each")
    args = parser.parse_args()

    from rich.console import Console
    from rich.table import Table

    from mtvideo.pipeline import Models, ProcessSettings, process_video
    from mtvideo.video import open_video

    settings = ProcessSettings(pose=args.pose, camera=args.camera, end_s=args.end, device="cpu")
    models = Models.load(settings)
    estimator = models.pose.estimator

    with open_video(args.video, end_s=args.end) as reader:
        frames = [f.image for f in reader]
    estimator(frames[0])  # warm-up
    pose_only, run = float("inf"), None
    for _ in range(max(args.rounds, 1)):
        t0 = time.perf_counter()
        for image in frames:
            estimator(image)
        pose_only = min(pose_only, (time.perf_counter() - t0) / len(frames))
        with tempfile.TemporaryDirectory() as tmp:
            this = process_video(args.video, replace(settings, output_dir=Path(tmp)), models)
        if run is None or this.seconds < run.seconds:
            run = this
    per_frame = run.summary["time_per_frame_s"]
    e2e = run.seconds / run.frames

    title = f"mtvideo process on {args.video.name} ({run.frames} frames, pose {models.pose.name})"
    table = Table(title=title)
    table.add_column("stage")
    table.add_column("ms / frame", justify="right")
    table.add_column("thread")
    threads = {"decode": "reader", "render": "writer", "write": "writer + main"}
    for stage in ("decode", "pose", "track", "model", "render", "write"):
        table.add_row(stage, f"{1000 * per_frame[stage]:.1f}", threads.get(stage, "main"))
    table.add_row("pose network alone", f"{1000 * pose_only:.1f}", "–")
    table.add_row("end to end (wall)", f"{1000 * e2e:.1f}", "–")
    console = Console()
    console.print(table)
    share = 1 - pose_only / e2e
    in_run = 1 - per_frame["pose"] / e2e
    console.print(
        f"end-to-end {1 / e2e:.2f} frames/s (fastest of {args.rounds}); end-to-end / pose-only "
        f"= {e2e / pose_only:.3f}; beyond the pose network: {100 * share:.1f} % of the total "
        f"against the pose network alone, {100 * in_run:.1f} % inside the same run "
        "(target < 15 %)"
    )


if __name__ == "__main__":
    main()
