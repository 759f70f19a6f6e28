"""Decode speed and memory: the example clip and a 10x longer copy of it.

    python benchmarks/decode.py [--video PATH] [--loops 10]

Each measurement runs in a fresh subprocess so its peak RSS is its own. The long video is made by
remuxing the clip's packets ten times end to end (no re-encode), so both files decode the same
pictures; streaming decode means their peak RSS must be about the same.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def make_looped(src: Path, dst: Path, loops: int) -> None:
    """Write ``loops`` copies of ``src``'s video packets one after the other into ``dst``."""
    import av

    with av.open(str(src)) as probe:
        stream = probe.streams.video[0]
        pts = sorted(p.pts for p in probe.demux(stream) if p.size)
    span = pts[-1] - pts[0] + (pts[1] - pts[0])
    with av.open(str(dst), "w") as out:
        out_stream = None
        for k in range(loops):
            with av.open(str(src)) as inp:
                in_stream = inp.streams.video[0]
                if out_stream is None:
                    out_stream = out.add_stream_from_template(in_stream)
                for packet in inp.demux(in_stream):
                    if not packet.size:
                        continue
                    packet.pts += k * span
                    packet.dts += k * span
                    packet.stream = out_stream
                    out.mux(packet)


def measure(path: Path) -> dict:
    """Decode every frame of ``path`` (as RGB arrays) and report speed and peak RSS."""
    from mtvideo.video import open_video

    t0 = time.perf_counter()
    n = 0
    checksum = 0
    with open_video(path) as reader:
        for frame in reader:
            n += 1
            checksum += int(frame.image[::64, ::64, 0].sum())
    elapsed = time.perf_counter() - t0
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"frames": n, "seconds": elapsed, "fps": n / elapsed, "peak_rss_mb": peak_kib / 1024}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", type=Path, default=REPO / "examples" / "campus_walk.mp4")
    parser.add_argument("--loops", type=int, default=10)
    parser.add_argument("--measure", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.measure)))
        return

    from rich.console import Console
    from rich.table import Table

    with tempfile.TemporaryDirectory() as tmp:
        looped = Path(tmp) / f"looped_x{args.loops}.mp4"
        make_looped(args.video, looped, args.loops)
        rows = []
        for label, path in ((args.video.name, args.video), (looped.name, looped)):
            proc = subprocess.run(
                [sys.executable, __file__, "--measure", str(path)],
                capture_output=True,
                text=True,
                check=True,
            )
            rows.append((label, json.loads(proc.stdout.strip().splitlines()[-1])))
    table = Table(title="mtvideo decode benchmark (PyAV, RGB frames)")
    for col in ("video", "frames", "seconds", "frames/s", "peak RSS (MB)"):
        table.add_column(col, justify="right")
    for label, r in rows:
        table.add_row(
            label,
            str(r["frames"]),
            f"{r['seconds']:.2f}",
            f"{r['fps']:.0f}",
            f"{r['peak_rss_mb']:.1f}",
        )
    console = Console()
    console.print(table)
    base, long = rows[0][1]["peak_rss_mb"], rows[1][1]["peak_rss_mb"]
    console.print(f"peak RSS difference: {100 * (long - base) / base:+.1f}% (must stay within 10%)")


if __name__ == "__main__":
    main()
