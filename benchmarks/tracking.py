"""Association speed of our tracker against boxmot's OcSort on the same detections.

    python benchmarks/tracking.py [--repeat 5] [--no-boxmot]
    python benchmarks/tracking.py --appearance 12     # the appearance study instead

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


# --- appearance study: synthetic crossings ------------------------------------------------------
# Two walking figures (torso, arms, legs, head; clothes in random colours, pixel noise) on a
# textured background approach each other and either pass or meet and turn back. The far one is
# not detected while less than 60 % of it is visible; keypoints it has behind the near one get
# confidence 0.1. Detections: boxes padded from the keypoints, 1.5 px jitter, scores 0.75-0.95.

SCENE_H, SCENE_W, SCENE_FRAMES = 360, 480, 50
PALETTE = ((200, 40, 40), (40, 60, 200), (40, 160, 60), (220, 200, 40), (30, 30, 30),
           (230, 230, 230), (120, 60, 160))  # fmt: skip
_KP_HEIGHT = (0.93, 0.95, 0.95, 0.94, 0.94, 0.81, 0.81, 0.63, 0.63, 0.47, 0.47, 0.52, 0.52,
              0.28, 0.28, 0.03, 0.03)  # fmt: skip


def skeleton(cx: float, foot_y: float, h: float, phase: float) -> np.ndarray:
    """(17, 2) COCO keypoints of a walking figure of height ``h``."""
    swing, arm = 0.12 * h * np.sin(phase), 0.06 * h * np.sin(phase)
    dx = np.array([0, -0.02, 0.02, -0.045, 0.045, -0.13, 0.13, -0.15, 0.15, -0.15, 0.15,
                   -0.09, 0.09, -0.09, 0.09, -0.09, 0.09]) * h  # fmt: skip
    dx[[7, 8]] += (-arm, arm)
    dx[[9, 10]] += (-2 * arm, 2 * arm)
    dx[[13, 14]] += (swing / 2, -swing / 2)
    dx[[15, 16]] += (swing, -swing)
    return np.stack([cx + dx, foot_y - np.array(_KP_HEIGHT) * h], axis=1)


def draw_figure(img, k, h, shirt, trousers, rng) -> np.ndarray:
    import cv2

    t = max(2, int(0.07 * h))
    layer = np.zeros_like(img)
    mask = np.zeros(img.shape[:2], np.uint8)

    def p(i):
        return int(k[i, 0]), int(k[i, 1])

    for target, value in ((layer, None), (mask, 255)):
        for a, b in ((11, 13), (13, 15), (12, 14), (14, 16)):
            cv2.line(target, p(a), p(b), value or trousers, t + 2)
        cv2.fillConvexPoly(target, np.round(k[[5, 6, 12, 11]]).astype(np.int32), value or shirt)
        for a, b in ((5, 7), (7, 9), (6, 8), (8, 10)):
            cv2.line(target, p(a), p(b), value or shirt, t)
        cv2.circle(target, p(0), int(0.065 * h), value or (120, 150, 190), -1)
    noisy = np.clip(layer.astype(np.int16) + rng.normal(0, 12, img.shape), 0, 255)
    sel = mask > 0
    img[sel] = noisy.astype(np.uint8)[sel]
    return sel


def crossing(rng, turn_back: bool, same_clothes: bool):
    """Frames (RGB), detections per frame [(box, score, keypoints)] and ground truth rows."""
    import cv2

    h, meet, speed = rng.uniform(90, 130), int(rng.integers(18, 26)), rng.uniform(2.0, 4.0)
    ya = rng.uniform(220, 300)
    yb = ya + rng.uniform(4, 14)  # b is nearer the camera
    t = np.arange(SCENE_FRAMES)
    steps = np.where(turn_back & (t > meet), 2 * meet - t, t)
    xs = (SCENE_W / 2 - speed * (meet - steps), SCENE_W / 2 + speed * (meet - steps))
    shirts = rng.choice(len(PALETTE), 2, replace=False)
    trousers = rng.choice(len(PALETTE), 2, replace=False)
    if same_clothes:
        shirts[1], trousers[1] = shirts[0], trousers[0]
    bg_rng = np.random.default_rng(int(rng.integers(1 << 30)))
    noise = bg_rng.random((SCENE_H, SCENE_W, 3)) * 80 + 100
    background = cv2.GaussianBlur(noise.astype(np.uint8), (7, 7), 0)
    frames, dets, gt = [], [], []
    for f in range(SCENE_FRAMES):
        img = background.copy()
        kps, masks = {}, {}
        for i in (0, 1):  # a (far) first
            kps[i] = skeleton(xs[i][f], (ya, yb)[i], h, 0.5 * f * speed / 3 + i)
            masks[i] = draw_figure(img, kps[i], h, PALETTE[shirts[i]], PALETTE[trousers[i]], bg_rng)
        visible = (1.0 - (masks[0] & masks[1]).sum() / max(masks[0].sum(), 1), 1.0)
        frame_dets = []
        for i in (0, 1):
            k = kps[i]
            box = np.array([k[:, 0].min() - 0.1 * h, k[:, 1].min() - 0.1 * h,
                            k[:, 0].max() + 0.1 * h, k[:, 1].max() + 0.05 * h])  # fmt: skip
            gt.append((f + 1, i + 1, box))
            if visible[i] < 0.6:
                continue
            conf = np.full(17, 0.9)
            if i == 0:
                behind = (k[:, 0] > kps[1][:, 0].min()) & (k[:, 0] < kps[1][:, 0].max())
                conf[behind] = 0.1
            kp = np.concatenate([k + rng.normal(0, 1.0, k.shape), conf[:, None]], axis=1)
            frame_dets.append((box + rng.normal(0, 1.5, 4), rng.uniform(0.75, 0.95), kp))
        frames.append(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
        dets.append(frame_dets)
    return frames, dets, gt


def score_crossing(scene, config, use_keypoints: bool):
    from mtvideo.tracking import DeepOCSort
    from mtvideo.tracking.boxes import xyxy_to_xywh
    from mtvideo.tracking.metrics import evaluate
    from mtvideo.tracking.mot_io import MotRows

    frames, dets, gt = scene
    tracker = DeepOCSort(config, fps=10.0)
    rows = []
    for f, (img, fd) in enumerate(zip(frames, dets, strict=True)):
        boxes = np.array([d[0] for d in fd]).reshape(-1, 4)
        scores = np.array([d[1] for d in fd])
        kps = np.array([d[2] for d in fd]).reshape(-1, 17, 3) if use_keypoints else None
        out = tracker.update(boxes, scores, img, kps)
        rows += [(f + 1, i, b) for i, b in zip(out.ids, out.boxes, strict=True)]

    def mot(r):
        return MotRows(np.array([x[0] for x in r]), np.array([x[1] for x in r]),
                       xyxy_to_xywh(np.array([x[2] for x in r])), np.ones(len(r)))  # fmt: skip

    return evaluate(mot(gt), mot(rows))


def appearance_study(scenes_per_case: int) -> None:
    from rich.console import Console
    from rich.table import Table

    from mtvideo.tracking import TrackerConfig

    variants = {
        "motion only": (TrackerConfig(appearance=False, cmc=False), True),
        "colour, keypoints, AW": (TrackerConfig(cmc=False), True),
        "colour, keypoints, no AW": (TrackerConfig(cmc=False, adaptive_weighting=False), True),
        "colour, box bands, AW": (TrackerConfig(cmc=False), False),
    }
    table = Table(title=f"synthetic crossings, {scenes_per_case} scenes each: ID switches / IDF1")
    table.add_column("case")
    for name in variants:
        table.add_column(name, justify="right")
    for turn_back in (False, True):
        for same in (False, True):
            rng = np.random.default_rng(7)
            scenes = [crossing(rng, turn_back, same) for _ in range(scenes_per_case)]
            cells = []
            for config, use_kps in variants.values():
                res = [score_crossing(s, config, use_kps) for s in scenes]
                idsw = sum(r.id_switches for r in res)
                cells.append(f"{idsw} / {np.mean([r.idf1 for r in res]):.1f}")
            case = ("meet, turn back" if turn_back else "pass") + (", same clothes" if same else "")
            table.add_row(case, *cells)
    Console().print(table)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--no-boxmot", action="store_true", help="time our tracker only")
    parser.add_argument(
        "--appearance", type=int, metavar="N", default=0,
        help="instead, measure appearance on N synthetic crossings of each kind",
    )  # fmt: skip
    parser.add_argument("--boxmot-worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.appearance:
        appearance_study(args.appearance)
        return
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
