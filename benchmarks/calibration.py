"""Self-calibration on simulated cameras and on the example clip: the error tables of
docs/calibration.md.

    python benchmarks/calibration.py [--seed 0] [--n 48]      # simulator table
    python benchmarks/calibration.py --clip --poses FILE        # the example clip (YOLO poses)
    python benchmarks/calibration.py --ratios                   # keypoint heights of the bodies
    python benchmarks/calibration.py --kitti-ratios             # ... of real OpenPifpaf people
    python benchmarks/calibration.py --lenses                   # ... through barrel lenses
    python benchmarks/calibration.py ... --no-facing            # ablation: no per-person facing
    python benchmarks/calibration.py ... --no-lens              # ablation: a pinhole fit

The simulator draws ``--n`` cameras (height 1.5–10 m; pitch 0–35°, below 4 m at most the half
vertical FOV so that whole adults are in view; horizontal FOV 30–90°; roll −5…5°; 1280×720) with
crowds of 5–40 people (15 % children) walking for 40 frames at 2 fps, the detector noise model on
their keypoints; it prints each case (H50: the crowd's true median stature) and the error
quantiles by pitch and by crowd size. ``--lenses`` puts a barrel lens on every camera (radial
``k1`` drawn from −0.3 to 0, from a generator of its own: the same cameras and crowds otherwise)
and adds the error of the fitted ``k1``.
``--clip --poses FILE`` runs ``self_calibrate`` on the poses of ``examples/campus_walk.mp4`` (as
``mtvideo poses`` writes them) and compares with ``examples/campus_walk.camera.json``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mtvideo.calibration import self_calibrate, simple_pose_of  # noqa: E402
from mtvideo.calibration.geometry import hfov_from_focal  # noqa: E402
from mtvideo.calibration.simulated import simulated_crowd  # noqa: E402


def errors(result, camera, width: int) -> dict[str, float]:
    """Estimate minus truth (hfov relative %, height relative %, pitch and roll in degrees)."""
    h, p, r = simple_pose_of(camera)
    fov = hfov_from_focal(camera.K[0, 0], width)
    e = result.estimate
    out = {"height_%": 100 * (e["height_m"] / h - 1), "pitch_err": e["pitch_deg"] - p,
           "roll_err": e["roll_deg"] - r}  # fmt: skip
    out["hfov_%"] = math.nan if e.get("hfov_deg") is None else 100 * (e["hfov_deg"] / fov - 1)
    return out


def simulator_table(n: int, seed: int, bootstrap: int, lenses: bool = False) -> list[dict]:
    rng = np.random.default_rng(seed)
    lens_rng = np.random.default_rng(seed + 1000)
    rows = []
    print(f"{'h m':>5} {'pitch':>5} {'roll':>5} {'hfov':>5} {'ppl':>4} {'k1':>6} | {'ok':>3} "
          f"{'hfov %':>7} {'h %':>6} {'pitch':>6} {'roll':>6} {'k1':>6} {'H50':>5}  s  "
          "reason")  # fmt: skip
    for _ in range(n):
        h = float(rng.uniform(1.5, 10.0))
        hfov = float(rng.uniform(30.0, 90.0))
        # a camera below 4 m pitched beyond its half vertical FOV sees no adult whole beyond a
        # few metres (the crowd would be children): keep the horizon in view there
        vhalf = math.degrees(math.atan(math.tan(math.radians(hfov / 2)) * 720 / 1280))
        pitch = float(rng.uniform(0.0, 35.0 if h >= 4.0 else min(35.0, vhalf)))
        roll = float(rng.choice([-5.0, 0.0, 2.0, 5.0]))
        people = int(rng.choice([5, 10, 20, 40]))
        k1 = float(lens_rng.uniform(-0.3, 0.0)) if lenses else 0.0
        crowd = simulated_crowd(rng, h, pitch, roll, hfov, n_people=people, k1=k1)
        t0 = time.perf_counter()
        res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=bootstrap)
        dt = time.perf_counter() - t0
        row = {"height": h, "pitch": pitch, "roll": roll, "hfov": hfov, "people": people,
               "k1": k1, "stature": float(np.median(crowd.statures)), "ok": res.ok,
               "seconds": dt, "reason": res.reason}  # fmt: skip
        if res.estimate:
            row.update(errors(res, crowd.camera, crowd.image_size[0]))
            row["k1_err"] = float(res.estimate.get("k1") or 0.0) - k1
        rows.append(row)
        print(f"{h:5.1f} {pitch:5.1f} {roll:5.1f} {hfov:5.0f} {people:4d} {k1:6.2f} | "
              f"{'yes' if res.ok else 'no':>3} {row.get('hfov_%', math.nan):7.1f} "
              f"{row.get('height_%', math.nan):6.1f} {row.get('pitch_err', math.nan):6.2f} "
              f"{row.get('roll_err', math.nan):6.2f} {row.get('k1_err', math.nan):6.2f} "
              f"{row['stature']:5.2f} {dt:3.0f}  {'' if res.ok else res.reason[:60]}")  # fmt: skip
    return rows


def summary(rows: list[dict]) -> None:
    print(
        "\n| cameras | cases | calibrated | |hfov err| % median / 90 % | |height err| % | "
        "|pitch err| ° | |roll err| ° | |k1 err| |"
    )
    print("|---|---|---|---|---|---|---|---|")
    groups = [
        (f"pitch {lo:g}–{hi:.0f}°", [r for r in rows if lo <= r["pitch"] < hi])
        for lo, hi in ((0, 5), (5, 15), (15, 25), (25, 35.1))
    ]
    groups += [
        (
            f"pitch ≥ 5°, {a}–{b} people",
            [r for r in rows if r["pitch"] >= 5 and a <= r["people"] <= b],
        )
        for a, b in ((5, 10), (20, 40))
    ]
    groups.append(("all pitch ≥ 5°", [r for r in rows if r["pitch"] >= 5]))
    for label, sel in groups:
        ok = [r for r in sel if r["ok"]]

        def q(key: str, digits: int = 1, ok: list[dict] = ok) -> str:
            v = np.abs([r[key] for r in ok if np.isfinite(r.get(key, math.nan))])
            if not len(v):
                return "–"
            return f"{np.median(v):.{digits}f} / {np.percentile(v, 90):.{digits}f}"

        print(
            f"| {label} | {len(sel)} | {len(ok)} | {q('hfov_%')} | {q('height_%')} | "
            f"{q('pitch_err')} | {q('roll_err')} | {q('k1_err', 2)} |"
        )


def clip(poses: Path, bootstrap: int) -> None:
    from mtvideo.camera import Camera
    from mtvideo.pose.jsonio import read_poses

    frames = [(f.time_s, f.people) for f in read_poses(poses)]
    for label, sample in (("all 150 frames", frames), ("every 2nd frame (75)", frames[::2])):
        t0 = time.perf_counter()
        res = self_calibrate(sample, (768, 576), bootstrap=bootstrap)
        cam = Camera.from_file(ROOT / "examples" / "campus_walk.camera.json")
        h, p, r = simple_pose_of(cam)
        fov = hfov_from_focal(cam.K[0, 0], 768)
        d = res.describe()
        print(f"{label}: ok={res.ok} ({res.reason}) in {time.perf_counter() - t0:.1f} s")
        print(f"  truth    hfov {fov:.2f}°  height {h:.3f} m  pitch {p:.2f}°  roll {r:.2f}°")
        est = res.estimate
        fov_e = est.get("hfov_deg")
        print(f"  estimate hfov {fov_e if fov_e is None else round(fov_e, 2)}° "
              f"± {d['hfov_deg_std']}  height {est['height_m']:.3f} ± {d['height_m_std']} m  "
              f"pitch {est['pitch_deg']:.2f} ± {d['pitch_deg_std']}°  "
              f"roll {est['roll_deg']:.2f} ± {d['roll_deg_std']}°  "
              f"k1 {est.get('k1') or 0.0:.3f} ± {d['k1_std']}  "
              f"({d['n_people']} people, {d['n_observations']} observations)")  # fmt: skip
        if fov_e is not None:
            print(
                f"  errors   hfov {100 * (fov_e / fov - 1):+.1f} %  "
                f"height {100 * (est['height_m'] / h - 1):+.1f} %  "
                f"pitch {est['pitch_deg'] - p:+.2f}°  roll {est['roll_deg'] - r:+.2f}°"
            )


def ratios(n: int, seed: int) -> None:
    """Mean height (and forward offset) of each keypoint over walking adults, in statures."""
    from mtvideo.pose.types import COCO_KEYPOINTS
    from mtvideo.synth.gait import joint_angles
    from mtvideo.synth.skeleton import keypoints_body_frame, make_bodies, sample_heights
    from mtvideo.synth.trajectories import synthetic_trajectories

    rng = np.random.default_rng(seed)
    xy, _ = synthetic_trajectories(rng, n, 20, 0.5)
    speed = np.linalg.norm(np.gradient(xy, 0.5, axis=1), axis=-1)
    h = sample_heights(rng, n, child_fraction=0.0)
    kp = keypoints_body_frame(make_bodies(h, rng), joint_angles(rng, make_bodies(h, rng), speed,
                                                                0.5))  # fmt: skip
    z = kp[..., 2] / h[:, None, None]
    x = kp[..., 0] / h[:, None, None]
    for k, name in enumerate(COCO_KEYPOINTS):
        print(
            f"{name:15s} height {z[..., k].mean():.4f} ± {z[..., k].std():.4f}  "
            f"forward {x[..., k].mean():+.4f}"
        )
    parts = {"head": [0, 1, 2, 3, 4], "shoulders": [5, 6], "hips": [11, 12], "ankles": [15, 16]}
    for lo, hi in ((0, 0.3), (0.3, 0.8), (0.8, 1.2), (1.2, 1.6), (1.6, 2.5)):
        sel = (speed >= lo) & (speed < hi)
        fwd = {p: round(float(x[..., v].mean(-1)[sel].mean()), 4) for p, v in parts.items()}
        print(f"speed {lo}–{hi} m/s forward offsets {fwd}")


def kitti_ratios(path: Path, max_depth_m: float = 30.0, seed: int = 0) -> None:
    """Where real OpenPifpaf keypoints sit on KITTI's pedestrians (MonoLoco's ``train.json``: the
    keypoints, the intrinsics they imply and the 3D box, whose ``y`` is its bottom, the ground).

    A keypoint's height above the ground is ``y - (v - cy) z / fy`` at the person's depth ``z``.
    Printed per part: its median as a fraction of the box height, the same relative to the
    face's (the mean of nose, eyes and ears: free of how the box height relates to the stature),
    and that relative height in the simulator's statures, beside the simulator's own ratio;
    with a 90 % bootstrap interval over the people (a mirrored copy counts with its original)."""
    import json

    from mtvideo.calibration.observations import KEYPOINT_RATIOS, MIN_CONFIDENCE
    from mtvideo.model.geometry import intrinsics_from_normalized

    d = json.loads(path.read_text())["train"]
    X, Y = np.asarray(d["X"], float), np.asarray(d["Y"], float)
    kps = np.asarray(d["kps"], float).reshape(len(X), 3, 17).transpose(0, 2, 1)
    parts = {"face": [0, 1, 2, 3, 4], "shoulders": [5, 6], "hips": [11, 12], "ankles": [15, 16]}
    heights = np.full((len(X), len(parts)), np.nan)
    for i in range(len(X)):
        K = intrinsics_from_normalized(X[i], kps[i, :, :2])
        z, r, psi, box_h = Y[i, 2], Y[i, 3], Y[i, 1], Y[i, 4]
        if z > max_depth_m:
            continue
        y_ground = r * np.cos(psi)
        for j, idx in enumerate(parts.values()):
            conf = kps[i, idx, 2]
            if (conf >= MIN_CONFIDENCE).any():
                w = np.where(conf >= MIN_CONFIDENCE, conf, 0.0)
                v = np.average(kps[i, idx, 1], weights=w)
                heights[i, j] = (y_ground - (v - K[1, 2]) * z / K[1, 1]) / box_h
    # a mirrored copy (the flipped image, detected again) has its original's label file, depth
    # and box: one person, one resampling unit
    key = [f"{n}:{y[2]:.2f}:{y[4]:.2f}" for n, y in zip(d["names"], Y, strict=True)]
    person = np.unique(key, return_inverse=True)[1]
    ok = np.isfinite(heights).all(axis=1)
    sim = {p: float(np.mean([KEYPOINT_RATIOS[k] for k in v])) for p, v in parts.items()}
    rng = np.random.default_rng(seed)
    people = np.unique(person[ok])
    print(f"KITTI train.json: {ok.sum()} instances ({len(people)} people) within {max_depth_m} m "
          f"with every part seen at confidence >= {MIN_CONFIDENCE}")  # fmt: skip
    print(f"{'part':10s} {'/ box h':>8s} {'/ face':>8s} {'in statures':>12s} "
          f"{'90 % interval':>16s} {'simulator':>10s}")  # fmt: skip
    rows_of = [np.flatnonzero(person[ok] == p) for p in people]
    draws = [np.concatenate([rows_of[i] for i in rng.integers(len(people), size=len(people))])
             for _ in range(1000)]  # fmt: skip
    for j, name in enumerate(parts):
        rel = heights[ok, j] / heights[ok, 0]
        in_statures = np.median(rel) * sim["face"]
        # each person drawn with replacement, all their rows counted as often as drawn
        boot = [np.median(rel[rows]) * sim["face"] for rows in draws]
        lo, hi = np.percentile(boot, [5, 95])
        print(f"{name:10s} {np.median(heights[ok, j]):8.3f} {np.median(rel):8.3f} "
              f"{in_statures:12.3f} {f'{lo:.3f}–{hi:.3f}':>16s} {sim[name]:10.3f}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=48)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bootstrap", type=int, default=20)
    ap.add_argument("--clip", action="store_true")
    ap.add_argument("--poses", type=Path, help="poses of the example clip (mtvideo poses -o)")
    ap.add_argument("--ratios", action="store_true")
    ap.add_argument(
        "--kitti-ratios",
        type=Path,
        nargs="?",
        const=ROOT.parent / "shared" / "data" / "kitti_pifpaf" / "train.json",
        help="keypoint heights of real OpenPifpaf people (default: ../shared/data/kitti_pifpaf)",
    )
    ap.add_argument("--lenses", action="store_true", help="a barrel lens on every simulated camera")
    ap.add_argument(
        "--no-lens", action="store_true", help="ablation: fit a pinhole (no lens distortion)"
    )
    ap.add_argument(
        "--no-facing",
        action="store_true",
        help="ablation: no facing direction of their own for the people who stand",
    )
    args = ap.parse_args()
    if args.no_facing:
        from mtvideo.calibration import people

        people.USE_FACING = False
    if args.no_lens:
        from mtvideo.calibration import people

        people.FIT_LENS = False
    if args.ratios:
        ratios(4000, args.seed)
    elif args.kitti_ratios:
        kitti_ratios(args.kitti_ratios)
    elif args.clip:
        if args.poses is None:
            ap.error(
                "--clip needs --poses FILE (from mtvideo poses examples/campus_walk.mp4 -o FILE)"
            )
        clip(args.poses, args.bootstrap)
    else:
        summary(simulator_table(args.n, args.seed, args.bootstrap, args.lenses))


if __name__ == "__main__":
    main()
