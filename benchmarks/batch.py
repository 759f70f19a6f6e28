"""Batch throughput: videos per hour and CPU utilisation for ``--jobs 1`` and ``--jobs 2``.

    python benchmarks/batch.py [--copies 4] [--end 5] [--jobs 1 2]

Copies the example clip into a temporary folder and runs ``mtvideo process FOLDER --jobs J`` on
it in a subprocess (cold: models are loaded by each worker, as in real use). CPU utilisation is the
CPU time of the whole process tree over wall time × cores.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run(folder: Path, out: Path, jobs: int, end: float) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "mtvideo", "-q", "process", str(folder), "--output", str(out),
           "--jobs", str(jobs), "--end", str(end), "--pose", "yolo",
           "--camera", str(REPO / "examples" / "campus_walk.camera.json")]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=4)
    parser.add_argument("--end", type=float, default=5.0, help="seconds of each copy to process")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()

    from rich.console import Console
    from rich.table import Table

    cores = os.cpu_count() or 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "videos"
        folder.mkdir()
        for i in range(args.copies):
            shutil.copy(REPO / "examples" / "campus_walk.mp4", folder / f"clip_{i:02d}.mp4")
        for jobs in args.jobs:
            out = Path(tmp) / f"out_{jobs}"
            r = run(folder, out, jobs, args.end)
            rows.append((jobs, r))
    table = Table(title=f"mtvideo batch: {args.copies} videos × {args.end:g} s, {cores} cores")
    for col in ("--jobs", "wall (s)", "videos/hour", "CPU time (s)", "CPU utilisation"):
        table.add_column(col, justify="right")
    for jobs, r in rows:
        per_hour = 3600 * args.copies / r["wall"]
        util = 100 * r["cpu"] / (r["wall"] * cores)
        table.add_row(
            str(jobs), f"{r['wall']:.1f}", f"{per_hour:.0f}", f"{r['cpu']:.1f}", f"{util:.0f} %"
        )
    Console().print(table)


if __name__ == "__main__":
    main()
