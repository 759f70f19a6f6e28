"""End-to-end cost of ``mtvideo process`` on the CPU: stage by stage, against Ultralytics' own pose
tracking, on a 25 fps clip with and without the analysis rate, and with batches of frames.

    OMP_NUM_THREADS=1 python benchmarks/process.py [--video PATH] [--camera FILE] [--rounds 3]
        [--frames 40] [--frames25 150] [--only stages,ultralytics,fps25,batch]

Four parts, each printing a table:

* **stages**: the pose network alone over the clip (the floor no pipeline can beat), then the whole
  job in the same process, ``--rounds`` times in turn, keeping each one's fastest round: the speed
  of this shared VM drifts by 20 % from minute to minute, which a single pair of runs mistakes for
  pipeline cost. Prints each stage's time per frame (decode, render and write run in background
  threads, so they overlap the pose network) and the share of the total that is not the pose
  network, against the pose network alone and inside the same run.
* **ultralytics**: the clip's first ``--frames`` frames (40) copied to a temporary MP4, then as
  whole processes (start-up included, on the CPU, with the environment's thread settings):
  ``mtvideo process --no-video``, ``mtvideo process`` (with the annotated MP4) and Ultralytics'
  ``YOLO(weights).track(source, tracker="bytetrack.yaml", imgsz=1280)``, which decodes, runs the
  same network and tracks, but localizes, predicts and renders nothing. The three alternate in
  each round (in a rotating order); the table keeps the best and the median round of each, and the
  ratios are of the best rounds, in wall time and in CPU time (target: <= 1.10 without the MP4,
  <= 1.20 with it). Ultralytics' trackers need the ``lap`` package, which mtvideo does not depend
  on: ``pip install lap`` (the script says so when it is missing).
* **fps25**: the clip's frames (``--frames25``, all 150) re-timed to a 25 fps MP4 (written with
  PyAV to a temporary file), processed with ``--no-video`` at the default analysis rate and with
  ``--analysis-fps 0`` (every frame), alternating; prints the speed-up (target: >= 3), or
  "analysis-fps: not available" when ``process`` lacks the option. ``--retime25 hold`` (the
  default) keeps the scene's own clock: the 7 fps clip's 21.4 s become 536 frames at 25 fps, each
  source frame shown until the next one's time, as a 25 fps camera filming the same walk would
  record it (people move at their real speed, so the default rate analyses the scene as the
  accuracy table in docs/analysis_rate.md measures it). ``--retime25 fast`` plays the 150 frames
  one every 1/25 s instead (a 6 s clip whose people walk 3.6 times too fast). ``--repeat25 N``
  plays the clip N times back to back. Start-up (about 7 s of CPU) is paid by both, so the
  speed-up grows with the clip's length towards 25 / the analysis rate.
* **batch**: the YOLO backend's :meth:`batch` on ``--batch-frames`` frames at batch 1, 2 and 4:
  CPU and wall time per frame, and the largest keypoint difference from batch 1.

Before the whole-process parts, mtvideo's modules are byte-compiled when
``PYTHONDONTWRITEBYTECODE`` is set, as pip compiles an installed package (and Ultralytics).

Wall times on a shared VM include waiting for a core; CPU times (user + system of the whole
process) do not, so the tables give both. Run it with ``OMP_NUM_THREADS=1`` on a machine shared
with others, as for the tables in the README.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PARTS = ("stages", "ultralytics", "fps25", "batch")

#: Ultralytics' pose tracking as its users run it: one predictor over the video file
ULTRALYTICS_TRACK = """
import os, sys
os.environ.setdefault("YOLO_OFFLINE", "1")
os.environ.setdefault("YOLO_VERBOSE", "False")
from ultralytics import YOLO
frames = 0
for result in YOLO(sys.argv[1], task="pose").track(
    source=sys.argv[2], tracker="bytetrack.yaml", imgsz=int(sys.argv[3]), device="cpu",
    stream=True, verbose=False, save=False,
):
    frames += 1
print(frames)
"""


def write_clip(
    src: Path,
    dst: Path,
    frames: int | None,
    fps: float | None = None,
    repeat: int = 1,
    hold: bool = False,
) -> int:
    """Copy the first ``frames`` frames of ``src`` (``repeat`` times back to back) to an H.264 MP4
    timed at ``fps`` (default: the source's), nearly losslessly (CRF 12), so every contender
    decodes the same pixels. With ``hold`` the source's clock is kept: each source frame is
    written as many times as ``fps`` ticks fall before the next source frame's time (a 7 fps
    frame becomes 3 or 4 frames at 25 fps). Returns the number of frames written."""
    import av

    from mtvideo.video import open_video

    written = 0
    with av.open(str(dst), mode="w") as out:
        stream = None
        for _ in range(max(repeat, 1)):
            with open_video(src) as reader:
                if stream is None:
                    rate = Fraction(fps or reader.fps).limit_denominator(1001)
                    stream = out.add_stream("libx264", rate=rate)
                    stream.width, stream.height = reader.size
                    stream.pix_fmt = "yuv420p"
                    stream.options = {"crf": "12", "preset": "veryfast"}
                    stream.codec_context.time_base = 1 / rate
                step = 1.0 / reader.fps
                start = written / float(rate)  # this pass's start on the output clock
                for index, frame in enumerate(reader):
                    if frames is not None and index >= frames:
                        break
                    video_frame = av.VideoFrame.from_ndarray(frame.image, format="rgb24")
                    # ticks of 1/fps until the source's next frame is due (one without hold)
                    ends = start + (index + 1) * step
                    copies = max(round(ends * float(rate)) - written, 1) if hold else 1
                    for _ in range(copies):
                        video_frame.pts = written  # one tick of 1/fps per frame
                        video_frame.time_base = 1 / rate
                        out.mux(stream.encode(video_frame))
                        written += 1
        out.mux(stream.encode(None))
    return written


@dataclass(frozen=True)
class Timing:
    """One whole process: wall seconds, CPU seconds (user + system, all its threads) and peak
    resident memory in MB (the largest of the process and the children it waited for; mtvideo
    and Ultralytics run in one process each, so this is the tree's peak). On a VM shared with
    others the CPU time is the steadier of the two times: waiting for a core adds wall time, not
    CPU time."""

    wall: float
    cpu: float
    rss_mb: float = 0.0


def timed(cmd: list[str]) -> Timing:
    """Time one whole process; its output is kept only to report a failure."""
    with tempfile.TemporaryFile() as log:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            log.seek(0)
            tail = log.read().decode(errors="replace").strip().splitlines()[-5:]
            raise SystemExit(f"benchmark command failed ({proc.returncode}): {' '.join(cmd)}\n"
                             + "\n".join(tail))  # fmt: skip
    cpu = usage.ru_utime + usage.ru_stime
    return Timing(wall, cpu, usage.ru_maxrss / 1024)  # Linux reports kB


def alternate(commands: dict[str, Callable[[], Timing]], rounds: int) -> dict[str, list[Timing]]:
    """Run each command once per round, rotating the order, so drift hits all of them alike."""
    names = list(commands)
    runs: dict[str, list[Timing]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            runs[name].append(commands[name]())
            last = runs[name][-1]
            print(f"  round {r + 1}/{rounds} {name}: {last.wall:.1f} s wall, {last.cpu:.1f} s CPU",
                  file=sys.stderr)  # fmt: skip
    return runs


def timing_table(title: str, runs: dict[str, list[Timing]], frames: int, base: str, label: str):
    """Best and median wall time, best CPU time, and both as ratios to run ``base`` (``label``
    in the column headers)."""
    from rich.table import Table

    table = Table(title=title)
    cols = ["run", "best wall s", "median wall s", "best CPU s", "wall ms/frame", "peak RSS MB"]
    cols += [f"wall ÷ {label}", f"CPU ÷ {label}"]
    for col in cols:
        table.add_column(col, justify="left" if col == "run" else "right")
    for name, values in runs.items():
        wall = min(t.wall for t in values)
        cpu = min(t.cpu for t in values)
        row = [name, f"{wall:.2f}", f"{statistics.median(t.wall for t in values):.2f}",
               f"{cpu:.2f}", f"{1000 * wall / frames:.0f}",
               f"{max(t.rss_mb for t in values):.0f}"]  # fmt: skip
        if base is not None:
            row += [
                f"{wall / best(runs[base], 'wall'):.3f}",
                f"{cpu / best(runs[base], 'cpu'):.3f}",
            ]
        table.add_row(*row)
    return table


def best(values: list[Timing], what: str) -> float:
    return min(getattr(t, what) for t in values)


class Outputs:
    """A fresh output folder for every run, so no run finds an earlier one's files."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.count = 0

    def __call__(self) -> Path:
        self.count += 1
        return self.root / f"run{self.count}"


def byte_compile_mtvideo(console) -> None:
    """Write mtvideo's bytecode cache, as ``pip install`` does for every installed package.

    Under ``PYTHONDONTWRITEBYTECODE`` (set on the development VM) Python never caches the
    bytecode of an editable checkout, so every ``mtvideo process`` would compile mtvideo's own
    modules from source again (about 0.25 s of CPU there), while Ultralytics' files were
    compiled when pip installed them. An ordinary environment caches them on the first run."""
    import compileall

    import mtvideo

    if not sys.flags.dont_write_bytecode:
        return
    package = Path(mtvideo.__file__).parent
    compileall.compile_dir(str(package), quiet=1)
    console.print(f"PYTHONDONTWRITEBYTECODE is set: byte-compiled {package} as pip would")


def mtvideo_cmd(
    args: argparse.Namespace, video: Path, out: Path, *extra: str, camera: bool = True
) -> list[str]:
    cmd = [sys.executable, "-m", "mtvideo", "process", str(video), "--pose", "yolo"]
    if camera and args.camera is not None:
        cmd += ["--camera", str(args.camera)]
    if args.runtime is not None:
        cmd += ["--runtime", args.runtime]
    return [*cmd, "--imgsz", str(args.imgsz), "--device", "cpu", "--output", str(out), *extra]


def has_option(option: str) -> bool:
    proc = subprocess.run([sys.executable, "-m", "mtvideo", "process", "--help"],
                          capture_output=True, text=True, check=False,
                          env={**os.environ, "COLUMNS": "200"})  # fmt: skip
    return option in proc.stdout


def stages_part(args: argparse.Namespace, console) -> None:
    from rich.table import Table

    from mtvideo.pipeline import Models, ProcessSettings, process_video
    from mtvideo.pipeline.settings import CameraSettings, PoseSettings
    from mtvideo.video import open_video

    settings = ProcessSettings(
        pose=PoseSettings(backend=args.pose),
        camera=CameraSettings(file=args.camera),
        end_s=args.end,
        device="cpu",
    )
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
            output = replace(settings.output, dir=Path(tmp))
            this = process_video(args.video, replace(settings, output=output), models)
        if run is None or this.seconds < run.seconds:
            run = this
    per_frame = run.summary["time_per_frame_s"]
    e2e = run.seconds / run.frames

    title = f"mtvideo process on {args.video.name} ({run.frames} frames, pose {models.pose.name})"
    table = Table(title=title)
    table.add_column("stage")
    table.add_column("ms / frame", justify="right")
    table.add_column("thread")
    threads = {"decode": "reader", "pose": "pose", "render": "writer", "write": "writer + main"}
    for stage in ("decode", "pose", "track", "model", "render", "write"):
        if stage in per_frame:
            table.add_row(stage, f"{1000 * per_frame[stage]:.1f}", threads.get(stage, "main"))
    table.add_row("pose network alone", f"{1000 * pose_only:.1f}", "–")
    table.add_row("end to end (wall)", f"{1000 * e2e:.1f}", "–")
    console.print(table)
    share = 1 - pose_only / e2e
    in_run = 1 - per_frame["pose"] / e2e
    console.print(
        f"end-to-end {1 / e2e:.2f} frames/s (fastest of {args.rounds}); end-to-end / pose-only "
        f"= {e2e / pose_only:.3f}; beyond the pose network: {100 * share:.1f} % of the total "
        f"against the pose network alone, {100 * in_run:.1f} % inside the same run "
        "(target < 15 %)"
    )


ULTRALYTICS_EXPORT = """
import os, sys
os.environ.setdefault("YOLO_OFFLINE", "1")
os.environ.setdefault("YOLO_VERBOSE", "False")
from ultralytics import YOLO
print(YOLO(sys.argv[1], task="pose").export(format="openvino", imgsz=int(sys.argv[2])))
"""


def ultralytics_openvino(weights: Path, imgsz: int, tmp: Path) -> Path | None:
    """Ultralytics' own OpenVINO export of ``weights`` as its users make it (square ``imgsz``),
    written beside a copy of the weights in ``tmp``; None when OpenVINO is not installed."""
    if importlib.util.find_spec("openvino") is None:
        return None
    copy = tmp / "ultralytics_export" / weights.name
    copy.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(weights, copy)
    proc = subprocess.run([sys.executable, "-c", ULTRALYTICS_EXPORT, str(copy), str(imgsz)],
                          capture_output=True, text=True, check=True)  # fmt: skip
    return Path(proc.stdout.strip().splitlines()[-1])


def ultralytics_part(args: argparse.Namespace, console, tmp: Path) -> None:
    from mtvideo.pose.weights import resolve_yolo_weights

    if importlib.util.find_spec("lap") is None:
        console.print(
            "ultralytics: not run; its trackers need the lap package, which mtvideo does not "
            f"depend on: {Path(sys.executable).parent / 'pip'} install lap"
        )
        return
    weights = resolve_yolo_weights(None)
    clip = tmp / f"{args.video.stem}.first{args.frames}.mp4"
    n = write_clip(args.video, clip, args.frames)
    out = Outputs(tmp / "ultralytics_part")
    # one run beforehand, so that a compiled runtime's one-off export is in its cache
    first = timed(mtvideo_cmd(args, clip, out(), "--no-video", camera=False))
    console.print(f"first mtvideo run (exports the network once if not cached): {first.wall:.1f} s")

    def track(model: Path) -> Callable[[], Timing]:
        cmd = [sys.executable, "-c", ULTRALYTICS_TRACK, str(model), str(clip), str(args.imgsz)]
        return lambda: timed(cmd)

    commands = {
        "mtvideo --no-video": lambda: timed(
            mtvideo_cmd(args, clip, out(), "--no-video", camera=False)
        ),
        "mtvideo + MP4": lambda: timed(mtvideo_cmd(args, clip, out(), camera=False)),
        "mtvideo --no-video --camera": lambda: timed(mtvideo_cmd(args, clip, out(), "--no-video")),
        "ultralytics track": track(weights),
    }
    exported = ultralytics_openvino(weights, args.imgsz, tmp)
    if exported is not None:
        commands["ultralytics track, OpenVINO"] = track(exported)
    runs = alternate(commands, max(args.rounds, 1))
    title = f"whole processes on {n} frames of {args.video.name} (imgsz {args.imgsz})"
    console.print(timing_table(title, runs, n, "ultralytics track", "ultralytics"))

    def ratio(name: str, base: str) -> str:
        wall = best(runs[name], "wall") / best(runs[base], "wall")
        cpu = best(runs[name], "cpu") / best(runs[base], "cpu")
        return f"{wall:.3f} / {cpu:.3f}"

    lines = [
        f"ratios, best of {args.rounds} rounds (wall / CPU), no camera file:",
        f"  --no-video ÷ ultralytics track: {ratio('mtvideo --no-video', 'ultralytics track')}"
        " (target <= 0.80)",
        f"  with the MP4 ÷ ultralytics track: {ratio('mtvideo + MP4', 'ultralytics track')}"
        " (target <= 0.90)",
    ]
    if exported is not None:
        lines.append(
            "  --no-video ÷ ultralytics track on its OpenVINO export: "
            f"{ratio('mtvideo --no-video', 'ultralytics track, OpenVINO')} (target <= 1.05)"
        )
    peak = max(t.rss_mb for values in runs.values() for t in values)
    lines.append(f"peak RSS of any run: {peak:.0f} MB (target <= 1500)")
    console.print("\n".join(lines))


def fps25_part(args: argparse.Namespace, console, tmp: Path) -> None:
    clip = tmp / f"{args.video.stem}.25fps.mp4"
    hold = args.retime25 == "hold"
    n = write_clip(args.video, clip, args.frames25, 25.0, repeat=args.repeat25, hold=hold)
    if not has_option("--analysis-fps"):
        console.print(f"analysis-fps: not available (mtvideo process has no --analysis-fps; "
                      f"{n} frames at 25 fps not timed)")  # fmt: skip
        return
    out = Outputs(tmp / "fps25_part")
    commands = {
        "default rate": lambda: timed(mtvideo_cmd(args, clip, out(), "--no-video")),
        "--analysis-fps 0": lambda: timed(
            mtvideo_cmd(args, clip, out(), "--no-video", "--analysis-fps", "0")
        ),
    }
    runs = alternate(commands, max(args.rounds, 1))
    every = "--analysis-fps 0"
    how = "its own clock kept" if hold else "one source frame per 1/25 s"
    title = f"{args.video.name} re-timed to 25 fps ({how}): {n} frames, --no-video"
    console.print(timing_table(title, runs, n, every, "every frame"))
    wall = best(runs[every], "wall") / best(runs["default rate"], "wall")
    cpu = best(runs[every], "cpu") / best(runs["default rate"], "cpu")
    console.print(
        f"25 fps: the default analysis rate is {wall:.2f}x faster than every frame in wall time, "
        f"{cpu:.2f}x in CPU time (target >= 3)"
    )


def batch_part(args: argparse.Namespace, console) -> None:
    import numpy as np
    from rich.table import Table

    from mtvideo.pose.yolo_backend import YoloPoseEstimator
    from mtvideo.video import open_video

    estimator = YoloPoseEstimator(device="cpu", imgsz=args.imgsz)
    with open_video(args.video) as reader:
        frames = [f.image for _, f in zip(range(args.batch_frames), reader, strict=False)]
    estimator(frames[0])  # warm-up
    sizes = (1, 2, 4)
    cpu: dict[int, list[float]] = {n: [] for n in sizes}
    wall: dict[int, list[float]] = {n: [] for n in sizes}
    people: dict[int, list] = {}
    for _ in range(max(args.rounds, 1)):
        for size in sizes:
            c0, w0 = time.thread_time(), time.perf_counter()
            out = []
            for i in range(0, len(frames), size):
                out += estimator.batch(frames[i : i + size])
            cpu[size].append((time.thread_time() - c0) / len(frames))
            wall[size].append((time.perf_counter() - w0) / len(frames))
            people[size] = out

    def largest_difference(size: int) -> float:
        diffs = [0.0]
        for a, b in zip(people[1], people[size], strict=True):
            if len(a) != len(b):
                return float("inf")
            diffs += [float(np.abs(p.keypoints[:, :2] - q.keypoints[:, :2]).max())
                      for p, q in zip(a, b, strict=True)]  # fmt: skip
        return max(diffs)

    title = (
        f"YOLO pose batches on {len(frames)} frames of {args.video.name} (CPU, imgsz {args.imgsz})"
    )
    table = Table(title=title)
    for col in (
        "batch",
        "CPU ms/frame (best)",
        "wall ms/frame (best)",
        "vs batch 1",
        "max |Δ kp| px",
    ):
        table.add_column(col, justify="right")
    for size in sizes:
        ratio = min(cpu[size]) / min(cpu[1])
        table.add_row(str(size), f"{1000 * min(cpu[size]):.0f}", f"{1000 * min(wall[size]):.0f}",
                      f"{ratio:.3f}", f"{largest_difference(size):.1e}")  # fmt: skip
    console.print(table)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--video", type=Path, default=REPO / "examples" / "campus_walk.mp4")
    parser.add_argument(
        "--camera", type=Path, default=REPO / "examples" / "campus_walk.camera.json"
    )
    parser.add_argument("--pose", default="yolo")
    parser.add_argument("--end", type=float, default=None, help="stages: only the first seconds")
    parser.add_argument("--rounds", type=int, default=2, help="alternating runs of each")
    parser.add_argument("--frames", type=int, default=40, help="ultralytics: frames compared")
    parser.add_argument("--frames25", type=int, default=150, help="fps25: frames re-timed")
    parser.add_argument(
        "--repeat25", type=int, default=1, help="fps25: the frames this many times back to back"
    )
    parser.add_argument(
        "--retime25",
        choices=("hold", "fast"),
        default="hold",
        help="fps25: keep the clip's clock (hold) or play its frames at 25 fps (fast)",
    )
    parser.add_argument("--imgsz", type=int, default=1280, help="YOLO inference size")
    parser.add_argument(
        "--runtime", default=None, help="mtvideo's --runtime (default: its own default)"
    )
    parser.add_argument("--batch-frames", type=int, default=16, help="batch: frames timed")
    parser.add_argument("--only", default=",".join(PARTS), help=f"parts: {','.join(PARTS)}")
    args = parser.parse_args()
    parts = [p.strip() for p in args.only.split(",") if p.strip()]
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        parser.error(f"--only: unknown part(s) {', '.join(unknown)}; choose from {PARTS}")

    from rich.console import Console

    console = Console(width=max(Console().width, 120))
    if "ultralytics" in parts or "fps25" in parts:  # whole processes: start-up counts
        byte_compile_mtvideo(console)
    with tempfile.TemporaryDirectory(prefix="mtvideo-bench-") as tmp:
        if "stages" in parts:
            stages_part(args, console)
        if "ultralytics" in parts:
            ultralytics_part(args, console, Path(tmp))
        if "fps25" in parts:
            fps25_part(args, console, Path(tmp))
        if "batch" in parts:
            batch_part(args, console)


if __name__ == "__main__":
    main()
