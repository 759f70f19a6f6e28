"""Association speed of our tracker against boxmot's OcSort on the same detections.

    python benchmarks/tracking.py [--repeat 5] [--no-boxmot]

Both trackers get the TUD-Campus and TUD-Stadtmitte detections of ``../shared/data/mot`` with
the official OC-SORT settings (det_thresh 0.6, max_age 30, min_hits 3, IoU 0.3, delta_t 3,
inertia 0.2; no appearance, no camera motion); only the per-frame ``update`` calls are timed
(best of ``--repeat`` runs). The table gives frames per second and our speed-up.

boxmot is installed only for this benchmark, in its own virtual environment
``benchmarks/.venv-boxmot``, created here on first use with ``--system-site-packages`` and a
``.pth`` file that points at the running interpreter's site-packages (so numpy, torch and
opencv are the project's, untouched), then ``pip install --no-deps boxmot lapx`` (lapx is the
only one of boxmot's dependencies its OcSort imports that the project lacks). boxmot then runs
in a subprocess of that environment.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "mot"
SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte")
BOXMOT_VENV = ROOT / "benchmarks" / ".venv-boxmot"
BOXMOT_PINS = ("boxmot==25.0.0", "lapx==0.11.1")


def load_frames(sequence: str) -> list[np.ndarray]:
    """Per frame, an (N, 5) array x1, y1, x2, y2, score (plain numpy: also used by the worker)."""
    det = np.loadtxt(DATA / sequence / "det.txt", delimiter=",", ndmin=2)
    frames = []
    for f in range(1, int(det[:, 0].max()) + 1):
        rows = det[det[:, 0] == f]
        xyxy = np.concatenate([rows[:, 2:4], rows[:, 2:4] + rows[:, 4:6]], axis=1)
        frames.append(np.concatenate([xyxy, rows[:, 6:7]], axis=1))
    return frames


def time_ours(frames: list[np.ndarray], repeat: int) -> tuple[float, int]:
    from mtvideo.tracking import DeepOCSort, TrackerConfig

    config = TrackerConfig(det_thresh=0.6, appearance=False, cmc=False, adaptive_weighting=False)
    best, rows = float("inf"), 0
    for _ in range(repeat):
        tracker = DeepOCSort(config, fps=25.0)
        start = time.perf_counter()
        rows = 0
        for dets in frames:
            rows += len(tracker.update(dets[:, :4], dets[:, 4]))
        best = min(best, time.perf_counter() - start)
    return best, rows


def time_boxmot(frames: list[np.ndarray], repeat: int) -> tuple[float, int]:
    from boxmot.trackers.box.ocsort.tracker import OcSort

    image = np.zeros((480, 640, 3), np.uint8)
    best, rows = float("inf"), 0
    for _ in range(repeat):
        tracker = OcSort(det_thresh=0.6, max_age=30, min_hits=3, iou_threshold=0.3,
                         delta_t=3, inertia=0.2)  # fmt: skip
        cls = [np.zeros((len(d), 1)) for d in frames]
        start = time.perf_counter()
        rows = 0
        for dets, c in zip(frames, cls, strict=True):
            rows += len(tracker.update(np.concatenate([dets, c], axis=1), image))
        best = min(best, time.perf_counter() - start)
    return best, rows


def ensure_boxmot_venv() -> Path:
    python = BOXMOT_VENV / "bin" / "python"
    if python.exists():
        return python
    print(f"creating {BOXMOT_VENV.relative_to(ROOT)} for boxmot (once)", file=sys.stderr)
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", str(BOXMOT_VENV)], check=True
    )
    (BOXMOT_VENV / ".gitignore").write_text("*\n")
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    Path(site, "project-site-packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         "--no-deps", *BOXMOT_PINS],
        check=True,
    )  # fmt: skip
    return python


def boxmot_results(repeat: int) -> dict[str, tuple[float, int]]:
    python = ensure_boxmot_venv()
    proc = subprocess.run(
        [str(python), __file__, "--boxmot-worker", "--repeat", str(repeat)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return {k: tuple(v) for k, v in json.loads(proc.stdout.strip().splitlines()[-1]).items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--no-boxmot", action="store_true", help="time our tracker only")
    parser.add_argument("--boxmot-worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    frames = {s: load_frames(s) for s in SEQUENCES}
    if args.boxmot_worker:
        print(json.dumps({s: time_boxmot(f, args.repeat) for s, f in frames.items()}))
        return

    from rich.console import Console
    from rich.table import Table

    ours = {s: time_ours(f, args.repeat) for s, f in frames.items()}
    theirs = {} if args.no_boxmot else boxmot_results(args.repeat)
    table = Table(title=f"association frames/s (best of {args.repeat})")
    for col in ("sequence", "frames", "mtvideo", "boxmot OcSort", "ratio", "rows ours/boxmot"):
        table.add_column(col, justify="right")
    for s in SEQUENCES:
        n = len(frames[s])
        fps_ours = n / ours[s][0]
        if s in theirs:
            fps_theirs = n / theirs[s][0]
            cells = (f"{fps_theirs:.0f}", f"{fps_ours / fps_theirs:.2f}×",
                     f"{ours[s][1]}/{theirs[s][1]}")  # fmt: skip
        else:
            cells = ("-", "-", f"{ours[s][1]}/-")
        table.add_row(s, str(n), f"{fps_ours:.0f}", *cells)
    Console().print(table)


if __name__ == "__main__":
    main()
