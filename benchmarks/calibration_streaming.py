"""Every analysed frame against a sample of them: what the self-calibration gains from the
streamed observations (issue 25, "every analysed frame's people").

Simulated cameras of the generalization test (``benchmarks/calibration.py --sim``'s mix) watch
ETH/UCY walkers for ``--frames`` frames at ``--fps``; each camera is self-calibrated from every
frame (what ``process`` does), from every ``--every``-th frame (what it did before: the people of
at most 100 frames spread over the video), and from as many frames in bursts
(:mod:`mtvideo.calibration.frame_sample`, what ``calibrate --frames`` reads).

    python benchmarks/calibration_streaming.py --cameras 24 --frames 4200 --fps 7 --people 60 \
        --every 42
    python benchmarks/calibration_streaming.py --cameras 40 --frames 150 --fps 7 --every 2

``--run-spacing 0`` thins a long clip's observations in runs of consecutive ones (the rule
before ``observations.RUN_SPACING_S``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
KEYS = (("hfov_deg", "FOV"), ("height_m", "height"), ("pitch_deg", "pitch"))


def _case(job: tuple) -> dict:
    from mtvideo.calibration import observations, self_calibrate, simple_pose_of
    from mtvideo.synth.crowd import real_crowd

    index, cam, args = job
    if args.run_spacing is not None:
        observations.RUN_SPACING_S = args.run_spacing
    cam = dataclasses.replace(cam, n_people=args.people) if args.people else cam
    crowd = real_crowd(
        np.random.default_rng([args.seed, index]), cam, str(args.eth_ucy), args.frames, args.fps
    )
    row: dict = {"index": index, "hfov": cam.hfov_deg, "people": cam.n_people}
    if crowd is None:
        return row
    h, p, _ = simple_pose_of(crowd.camera)
    truth = {"hfov_deg": cam.hfov_deg, "height_m": h, "pitch_deg": p}
    row["pitch"] = p
    from mtvideo.calibration.frame_sample import sample_indices

    budget = math.ceil(len(crowd.frames) / args.every)
    bursts = [crowd.frames[i] for i in sample_indices(len(crowd.frames), budget, args.fps)]
    sampled = crowd.frames[:: args.every]
    for name, frames in (("every", crowd.frames), ("sampled", sampled), ("bursts", bursts)):
        t0 = time.process_time()
        res = self_calibrate(frames, crowd.image_size, bootstrap=args.bootstrap)
        out = {"ok": res.ok, "cpu_s": time.process_time() - t0, "people": res.n_people}
        if res.ok:
            for key, _ in KEYS:
                est, band = res.estimate[key], res.interval[key]
                err = est - truth[key]
                out[key] = err if key == "pitch_deg" else 100 * err / truth[key]
                out[f"in_{key}"] = bool(band[0] <= truth[key] <= band[1])
        row[name] = out
    return row


def _table(rows: list[dict], args: argparse.Namespace) -> None:
    print(f"\n{len(rows)} cameras, {args.frames} frames at {args.fps:g} fps, "
          f"people {'as drawn' if not args.people else args.people}, sample 1 frame in "
          f"{args.every}\n")  # fmt: skip
    print(
        "| frames used | calibrated | \\|FOV err\\| % median / p90 / mean | \\|height err\\| % "
        "median | \\|pitch err\\| ° median | in 68 %: FOV / height / pitch | CPU s median |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    labels = (("every", "every frame"), ("sampled", f"1 frame in {args.every}"),
              ("bursts", "as many, in bursts (calibrate)"))  # fmt: skip
    for name, label in labels:
        got = [r[name] for r in rows if name in r]
        ok = [g for g in got if g["ok"]]
        if not ok:
            print(f"| {label} | 0 of {len(got)} | – | – | – | – | – |")
            continue
        fov = np.abs([g["hfov_deg"] for g in ok])
        cover = " / ".join(f"{100 * np.mean([g[f'in_{k}'] for g in ok]):.0f}" for k, _ in KEYS)
        print(f"| {label} | {len(ok)} of {len(got)} | {np.median(fov):.1f} / "
              f"{np.percentile(fov, 90):.1f} / {fov.mean():.1f} | "
              f"{np.median(np.abs([g['height_m'] for g in ok])):.1f} | "
              f"{np.median(np.abs([g['pitch_deg'] for g in ok])):.2f} | {cover} % | "
              f"{np.median([g['cpu_s'] for g in got]):.1f} |")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cameras", type=int, default=24)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=int, default=4200)
    ap.add_argument("--fps", type=float, default=7.0)
    ap.add_argument("--people", type=int, default=0, help="people per camera (0: as drawn, 5-40)")
    ap.add_argument("--every", type=int, default=42, help="the sample: every k-th frame")
    ap.add_argument("--bootstrap", type=int, default=50)
    ap.add_argument("--run-spacing", type=float, help="observations.RUN_SPACING_S (0: old runs)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--eth-ucy", type=Path, default=ROOT.parent / "shared" / "data" / "eth_ucy")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from mtvideo.synth.crowd import draw_cameras

    cams = draw_cameras(np.random.default_rng(args.seed), args.cameras, (5, 40), False, 0.5)
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, min(2, args.workers))) as pool:
        for row in pool.map(_case, [(i, c, args) for i, c in enumerate(cams)]):
            rows.append(row)
            parts = []
            for name in ("every", "sampled", "bursts"):
                g = row.get(name, {})
                fov = g.get("hfov_deg", math.nan)
                parts.append(f"{name} {'ok' if g.get('ok') else 'no'} fov {fov:6.1f} %")
            print(f"{row['index']:3d} fov {row['hfov']:4.0f} ppl {row['people']:3d} | "
                  + " | ".join(parts), flush=True)  # fmt: skip
    _table(rows, args)


if __name__ == "__main__":
    main()
