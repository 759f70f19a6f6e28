"""Self-calibration on simulated cameras and on the example clip: the error tables of
docs/calibration.md.

    python benchmarks/calibration.py [--seed 0] [--n 48]      # simulator table
    python benchmarks/calibration.py --clip --poses FILE        # the example clip (YOLO poses)
    python benchmarks/calibration.py --ratios                   # keypoint heights of the bodies
    python benchmarks/calibration.py --kitti-ratios             # ... of real OpenPifpaf people
    python benchmarks/calibration.py --lenses                   # ... through barrel lenses
    python benchmarks/calibration.py --timing [--poses FILE]    # CPU seconds, 40 / 600 frames
    python benchmarks/calibration.py ... --no-facing            # ablation: no per-person facing
    python benchmarks/calibration.py ... --no-motion            # ablation: no steady walking
    python benchmarks/calibration.py ... --motion-form accel    # the 2D acceleration form
    python benchmarks/calibration.py --motion-spread            # its spreads on ETH/UCY
    python benchmarks/calibration.py ... --no-lens              # ablation: a pinhole fit
    python benchmarks/calibration.py ... --k1-prior-sd 0.05     # ablation: the lens prior
    python benchmarks/calibration.py ... --lens-bic             # the lens only where it pays
    python benchmarks/calibration.py ... --face-sd 0.086        # refit: the facing prior
    python benchmarks/calibration.py ... --k1-max 0.05          # refit: the largest fitted k1
    python benchmarks/calibration.py ... --stature-prior gauss  # ablation: a Gaussian stature row
    python benchmarks/calibration.py --sim 200 [--people 5-40] [--level 20] [--workers 2]
                                                                # the generalization test
    python benchmarks/calibration.py --sim 100 --level 0 --frames 12 --fps 7 [--people 5-8]
                                     [--standing 0.5 --speed-scale 0.2]
                                                                # ... short clips, few people,
                                                                # people who barely move
    python benchmarks/calibration.py --sim 80 ... --scene-lines [vertical|all] [--principal-sd 0.03]
                                                                # ... with a scene of edges
    python benchmarks/calibration.py --clip --poses FILE --scene-lines vertical
    python benchmarks/calibration.py --sim 60 --level 0 --switch-off stature [--switch-off lean]
                                                                # the error budget: a simulated
                                                                # effect off (sim_effects.py)

The simulator draws ``--n`` cameras (height 1.5–10 m; pitch 0–35°, below 4 m at most the half
vertical FOV so that whole adults are in view; horizontal FOV 30–90°; roll −5…5°; 1280×720) with
crowds of 5–40 people (15 % children) walking for 40 frames at 2 fps, the detector noise model on
their keypoints; it prints each case (H50: the crowd's true median stature) and the error
quantiles by pitch and by crowd size. ``--lenses`` puts a barrel lens on every camera (radial
``k1`` drawn from −0.3 to 0, from a generator of its own: the same cameras and crowds otherwise)
and adds the error of the fitted ``k1``.
``--sim N`` is the generalization test of issue 25 (:mod:`mtvideo.synth.crowd`): ``N`` static
cameras of the issue's mix (FOV 30–90°, height 3–15 m, pitch 5–45°, roll −5…5°, a barrel lens on
``--lens-fraction`` of them, ``--people`` per crowd: a range ``LO-HI`` or a list ``A,B,C``) plus
``--level`` nearly level cameras that must fall back; real ETH/UCY walkers, each in view for 8 s
of the 40 frames at 2 fps; cameras run in a pool of ``--workers`` processes (at most 2). Each
camera's crowd and fit depend on ``--seed`` and its index only, not on the workers. It prints the
error medians / p90, the 68 % interval coverage and the fallbacks, and ``--jsonl FILE`` keeps the
per-camera rows (``--table FILE`` prints the table again from them). ``--frames`` and ``--fps``
set the clips' length and rate (a person is in view for 8 s or the whole clip), ``--standing``
the share of people who stand still and ``--speed-scale`` a factor on the others' walks
(:class:`mtvideo.synth.crowd.Motion`); ``--fit-intervals F1 F2 ...`` refits the intervals'
widening and the short tracks' term on such rows.
``--scene-lines`` gives every ``--sim`` camera a scene of straight edges
(:mod:`mtvideo.synth.scene_lines`, a generator of its own: the same cameras and crowds) and
``--principal-sd`` moves each camera's principal point off the image centre (the
self-calibration assumes the centre); with ``--clip`` the edges come from the clip's frames.
``--clip --poses FILE`` runs ``self_calibrate`` on the poses of ``examples/campus_walk.mp4`` (as
``mtvideo poses`` writes them) and compares with ``examples/campus_walk.camera.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))  # its helpers, also when loaded by path (tests)

from sim_effects import EFFECTS  # noqa: E402

from mtvideo.calibration import self_calibrate, simple_pose_of  # noqa: E402
from mtvideo.calibration.geometry import hfov_from_focal  # noqa: E402
from mtvideo.calibration.selfcal import short_track_widening  # noqa: E402
from mtvideo.synth.crowd import STANDING_FRACTION  # noqa: E402
from mtvideo.synth.simulated_crowd import simulated_crowd  # noqa: E402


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


def clip_backdrop(frames: list):
    """The grey frames the pipeline keeps for the scene-lines cue, spread over the cut
    (``frames`` of ``(time_s, people)`` at the clip's 7 fps): a ``Backdrop``."""
    from mtvideo.calibration.scene_lines import Backdrop
    from mtvideo.video import open_video

    in_cut = {round(t * 7.0): k for k, (t, _) in enumerate(frames)}
    backdrop = Backdrop(len(frames))
    with open_video(ROOT / "examples" / "campus_walk.mp4") as reader:
        for frame in reader:
            if frame.index in in_cut:
                backdrop.offer(in_cut[frame.index], frame.image)
    return backdrop


def clip_segments(frames: list) -> np.ndarray:
    """The scene's segments as the pipeline finds them: those of the median of the cut's
    backdrop (:func:`clip_backdrop`)."""
    return clip_backdrop(frames).segments()


def clip(poses: Path, bootstrap: int, scene_lines: str = "") -> None:
    from mtvideo.calibration import plumb_lines
    from mtvideo.camera import Camera
    from mtvideo.pose.jsonio import read_poses

    plumb_lines.USE_STRAIGHT = scene_lines == "all"
    frames = [(f.time_s, f.people) for f in read_poses(poses)]
    cuts = (
        ("all 150 frames", frames),
        ("every 2nd frame (75)", frames[::2]),
        ("frames 0-74", frames[:75]),
        ("frames 75-149", frames[75:150]),
        ("frames 0-11 (short clip)", frames[:12]),
        ("frames 0-29 (short clip)", frames[:30]),
    )
    for label, sample in cuts:
        t0 = time.perf_counter()
        lines = clip_segments(sample) if scene_lines else None
        res = self_calibrate(sample, (768, 576), bootstrap=bootstrap, lines=lines)
        cam = Camera.from_file(ROOT / "examples" / "campus_walk.camera.json")
        h, p, r = simple_pose_of(cam)
        fov = hfov_from_focal(cam.K[0, 0], 768)
        d = res.describe()
        print(f"{label}: ok={res.ok} ({res.reason}) in {time.perf_counter() - t0:.1f} s")
        if not res.estimate:
            continue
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
            truth = {"hfov_deg": fov, "height_m": h, "pitch_deg": p}
            inside = {k: (b := res.interval.get(k)) is not None and b[0] <= v <= b[1]
                      for k, v in truth.items()}  # fmt: skip
            print(f"  truth inside its 68 % interval: {inside}")


def timing(poses: Path | None, seed: int) -> None:
    """CPU seconds of one ``self_calibrate`` (default bootstrap) on 40- and 600-frame clips:
    simulated crowds (20 people, 7 fps), and with ``--poses`` the example clip's first 40
    frames and its 150 frames looped to 600 (times continued); each with the steady-walking
    cue and without (``people.USE_MOTION``), in the same run. The clip's cases read its scene's
    edges as ``process`` does by default: the CPU of the median frame and of its segments is
    counted with the fit's (the frames' decoding is the video stage's)."""
    from mtvideo.calibration import people

    cases = []
    for frames in (40, 600):
        crowd = simulated_crowd(np.random.default_rng(seed), 7.0, 16.5, 3.0, 36.0, 20, frames, 7.0)
        cases.append((f"simulated, 20 people, {frames} frames", crowd.frames, crowd.image_size,
                      None))  # fmt: skip
    if poses is not None:
        from mtvideo.pose.jsonio import read_poses

        clip = [(f.time_s, f.people) for f in read_poses(poses)]
        span = len(clip) / 7.0
        looped = [(t + k * span, p) for k in range(4) for t, p in clip]
        cases.append(("example clip, first 40 frames", clip[:40], (768, 576),
                      clip_backdrop(clip[:40])))  # fmt: skip
        cases.append((f"example clip looped, {len(looped)} frames", looped, (768, 576),
                      clip_backdrop(clip)))  # fmt: skip
    print(
        "| clip | observations used | CPU s without motion | CPU s with motion "
        "| ok without / with |"
    )
    print("|---|---|---|---|---|")
    setting = people.USE_MOTION
    for label, frames, size, backdrop in cases:
        cpu, ok = [], []
        for use in (False, True):
            people.USE_MOTION = use
            t0 = time.process_time()
            lines = None if backdrop is None else backdrop.segments()
            res = self_calibrate(frames, size, lines=lines)
            cpu.append(time.process_time() - t0)
            ok.append(res.ok)
        print(f"| {label} | {res.n_observations} | {cpu[0]:.2f} | {cpu[1]:.2f} | "
              f"{ok[0]} / {ok[1]} |")  # fmt: skip
    people.USE_MOTION = setting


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


# --- the generalization test (issue 25): real walkers, the camera mix -------------------

SIM_QUANTITIES = (("hfov_deg", "FOV"), ("height_m", "height"), ("pitch_deg", "pitch"))


def _sim_case(job: tuple) -> dict:
    """One camera of ``--sim``: draw its crowd (redrawing a camera that cannot see its crowd),
    self-calibrate, score against the truth. Module level so that a process pool can run it."""
    from mtvideo.synth.crowd import real_crowd

    index, seed, cam, eth_ucy, bootstrap, redraw, settings, with_lines, principal_sd, clip = job
    apply_settings(settings)
    from sim_effects import switch_off

    shape = {"frames": clip["frames"], "fps": clip["fps"], "motion": clip["motion"],
             **switch_off(clip.get("switch_off", ()))}  # fmt: skip
    # the principal point's offset from a generator of its own: the same cameras otherwise
    offset = np.random.default_rng([seed, index, 11]).normal(0.0, principal_sd, 2)
    offset = (float(offset[0]), float(offset[1])) if principal_sd else (0.0, 0.0)
    cam = dataclasses.replace(cam, principal_offset=offset)
    rng = np.random.default_rng([seed, index])
    redraws = 0
    crowd = real_crowd(rng, cam, eth_ucy, **shape)
    while crowd is None and redraws < 20:
        redraws += 1
        cam = redraw(np.random.default_rng([seed, index, redraws]), cam)
        cam = dataclasses.replace(cam, principal_offset=offset)
        crowd = real_crowd(rng, cam, eth_ucy, **shape)
    if crowd is None:
        raise RuntimeError(f"camera {index}: no visible crowd after {redraws} redraws")
    lines = None
    if with_lines:  # a scene of its own generator: the same cameras and crowds otherwise
        from mtvideo.calibration import plumb_lines
        from mtvideo.synth.scene_lines import scene_segments

        plumb_lines.USE_STRAIGHT = with_lines == "all"

        line_rng = np.random.default_rng([seed, index, 7])
        lines = scene_segments(line_rng, crowd.camera, n_vertical=int(line_rng.integers(0, 21)),
                               tilt_sd_deg=clip.get("edge_tilt_sd", 0.3))  # fmt: skip
    t0 = time.process_time()
    res = self_calibrate(crowd.frames, crowd.image_size, bootstrap=bootstrap, lines=lines)
    h, p, r = simple_pose_of(crowd.camera)
    truth = {"hfov_deg": cam.hfov_deg, "height_m": h, "pitch_deg": p, "roll_deg": r}
    row = {"index": index, "height": h, "pitch": p, "roll": r, "hfov": cam.hfov_deg,
           "k1": cam.k1, "people": cam.n_people, "level": abs(cam.pitch_deg) < 5.0,
           "redraws": redraws, "ok": res.ok, "reason": res.reason,
           "cpu_s": time.process_time() - t0,
           "n_seen": int(res.n_people), "n_obs": int(res.n_observations),
           "frames": clip["frames"], "fps": clip["fps"],
           "verticals": (res.extra or {}).get("scene_lines", {}).get("vertical", 0)}  # fmt: skip
    if res.estimate:
        row.update(errors(res, crowd.camera, crowd.image_size[0]))
        for key, _ in SIM_QUANTITIES:
            band = res.interval.get(key)
            row[f"in68_{key}"] = None if band is None else bool(band[0] <= truth[key] <= band[1])
            row[f"est_{key}"] = res.estimate.get(key)
            row[f"sd_{key}"] = res.spread.get(key)
        row["est_k1"] = res.estimate.get("k1")
        row["truth"] = truth
        row["solver_steps"] = res.extra.get("solver_steps")
        row["solver_converged"] = res.extra.get("solver_converged")
        row["track_s"] = res.extra.get("track_seconds")
        row["track_widening"] = short_track_widening(row["track_s"])
    return row


def sim_rows(args: argparse.Namespace) -> list[dict]:
    """Run every camera of ``--sim`` (in ``--workers`` processes), printing one line each."""
    import functools
    from concurrent.futures import ProcessPoolExecutor

    from mtvideo.synth.crowd import Motion, draw_cameras

    people, choices = args.people
    motion = Motion(args.standing, args.speed_scale)
    clip = {"frames": args.frames, "fps": args.fps, "motion": motion,
            "edge_tilt_sd": args.edge_tilt_sd, "switch_off": tuple(args.switch_off)}  # fmt: skip
    cams = draw_cameras(np.random.default_rng(args.seed), args.sim, people, choices,
                        args.lens_fraction, level=args.level)  # fmt: skip
    jobs = [
        (i, args.seed, c, str(args.eth_ucy), args.bootstrap,
         _redraw_level if i >= args.sim else functools.partial(_redraw_tilted, args.lens_fraction),
         fit_settings(args), args.scene_lines, args.principal_sd, clip)
        for i, c in enumerate(cams)
    ]  # fmt: skip
    # the level cameras spread among the tilted ones, so that a run cut short holds both kinds
    spacing = max(1, args.sim // max(args.level, 1))
    order = sorted(range(len(jobs)), key=lambda i: i if i < args.sim else (i - args.sim) * spacing)
    jobs = [jobs[i] for i in order]
    t0 = time.perf_counter()
    rows: list[dict] = []
    out = open(args.jsonl, "w") if args.jsonl else None  # noqa: SIM115 - kept open while running
    with ProcessPoolExecutor(max_workers=max(1, min(2, args.workers))) as pool:
        for row in pool.map(_sim_case, jobs):
            rows.append(row)
            if out:
                out.write(json.dumps(row) + "\n")
                out.flush()
            print(f"{row['index']:4d} h {row['height']:5.1f} pitch {row['pitch']:5.1f} "
                  f"roll {row['roll']:5.1f} fov {row['hfov']:5.1f} k1 {row['k1']:5.2f} "
                  f"ppl {row['people']:2d} | {'ok ' if row['ok'] else 'no '} "
                  f"fov {row.get('hfov_%', math.nan):6.1f} % "
                  f"h {row.get('height_%', math.nan):6.1f} %"
                  f" pitch {row.get('pitch_err', math.nan):6.2f} cpu {row['cpu_s']:4.0f} s"
                  f"{'' if row['ok'] else '  ' + row['reason'][:50]}", flush=True)  # fmt: skip
    if out:
        out.close()
    print(f"\n{len(rows)} cameras in {time.perf_counter() - t0:.0f} s wall, "
          f"{sum(r['cpu_s'] for r in rows):.0f} s of self-calibration CPU "
          f"({args.workers} workers, bootstrap {args.bootstrap}; {args.frames} frames at "
          f"{args.fps:g} fps, {motion}; {fit_settings(args)})")  # fmt: skip
    return rows


def fit_settings(args: argparse.Namespace) -> dict:
    """The ablations' settings of :mod:`mtvideo.calibration.people`, passed to every worker
    process with its job (a pool need not fork the parent's module state)."""
    from mtvideo.calibration import motion, people, stature_prior

    return {
        "USE_FACING": not args.no_facing,
        # a form asked for turns the cue on (when it is not the default)
        "USE_MOTION": (people.USE_MOTION or args.motion_form is not None) and not args.no_motion,
        "motion.FORM": args.motion_form or motion.FORM,
        "FIT_LENS": not args.no_lens,
        "K1_PRIOR_SD": people.K1_PRIOR_SD if args.k1_prior_sd is None else args.k1_prior_sd,
        "LENS_BIC": args.lens_bic or people.LENS_BIC,
        "FACE_SD": people.FACE_SD if args.face_sd is None else args.face_sd,
        "K1_MAX": people.K1_MAX if args.k1_max is None else args.k1_max,
        "stature_prior.FORM": args.stature_prior or stature_prior.FORM,
    }


def apply_settings(settings: dict) -> None:
    """Set :func:`fit_settings`' values in this process (``module.NAME`` for another module
    of :mod:`mtvideo.calibration` than ``people``)."""
    import importlib

    for key, value in settings.items():
        module, _, name = key.rpartition(".")
        setattr(importlib.import_module(f"mtvideo.calibration.{module or 'people'}"), name, value)


def _redraw_level(rng: np.random.Generator, cam):
    from mtvideo.synth.crowd import draw_cameras

    return draw_cameras(rng, 0, (cam.n_people,), True, 0.0, level=1)[0]


def _redraw_tilted(lens_fraction: float, rng: np.random.Generator, cam):
    from mtvideo.synth.crowd import draw_cameras

    return draw_cameras(rng, 1, (cam.n_people,), True, lens_fraction)[0]


def sim_table(rows: list[dict]) -> None:
    """The table docs/calibration.md quotes: errors of the calibrated tilted cameras, interval
    coverage, and how many fell back (tilted and level separately)."""
    groups = [("all tilted (pitch 5–45°)", [r for r in rows if not r["level"]])]
    groups += [(f"pitch {a}–{b}°", [r for r in rows if not r["level"] and a <= r["pitch"] < b])
               for a, b in ((5, 10), (10, 20), (20, 45.1))]  # fmt: skip
    groups += [(f"{a}–{b} people", [r for r in rows if not r["level"] and a <= r["people"] <= b])
               for a, b in ((5, 10), (11, 20), (21, 40))]  # fmt: skip
    groups += [("pinhole", [r for r in rows if not r["level"] and not r["k1"]]),
               ("barrel lens", [r for r in rows if not r["level"] and r["k1"]])]  # fmt: skip
    print(
        "\n| cameras | n | calibrated | |FOV err| % median / p90 | |height err| % median / p90 "
        "| |pitch err| ° median / p90 | |roll err| ° median | in 68 %: FOV / height / pitch |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, sel in groups:
        ok = [r for r in sel if r["ok"]]

        def q(key: str, digits: int = 1, ok: list[dict] = ok) -> str:
            v = np.abs([r[key] for r in ok if np.isfinite(r.get(key, math.nan))])
            return "–" if not len(v) else (
                f"{np.median(v):.{digits}f} / {np.percentile(v, 90):.{digits}f}")  # fmt: skip

        def cover(key: str, ok: list[dict] = ok) -> str:
            v = [r[f"in68_{key}"] for r in ok if r.get(f"in68_{key}") is not None]
            return "–" if not v else f"{100 * np.mean(v):.0f} %"

        roll = np.abs([r["roll_err"] for r in ok if np.isfinite(r.get("roll_err", math.nan))])
        print(f"| {label} | {len(sel)} | {len(ok)} ({100 * len(ok) / max(len(sel), 1):.0f} %) | "
              f"{q('hfov_%')} | {q('height_%')} | {q('pitch_err', 2)} | "
              f"{np.median(roll) if len(roll) else math.nan:.2f} | "
              f"{cover('hfov_deg')} / {cover('height_m')} / {cover('pitch_deg')} |")  # fmt: skip
    level = [r for r in rows if r["level"]]
    if level:
        back = [r for r in level if not r["ok"]]
        print(f"\nlevel cameras (pitch −1…2°): {len(back)} of {len(level)} fell back")
        kinds = [r["reason"].split(":")[0] for r in back]  # the reason without its numbers
        for kind in sorted(set(kinds)):
            print(f"  {kinds.count(kind):3d} × {kind}")
        for r in (r for r in level if r["ok"]):
            print(f"  calibrated although level: pitch {r['pitch']:.1f}°, k1 {r['k1']:.2f}, "
                  f"FOV error {r['hfov_%']:+.0f} %")  # fmt: skip
    redrawn = sum(r["redraws"] > 0 for r in rows)
    print(f"cameras redrawn because no crowd fitted in their view: {redrawn}")


def check_clip_shape(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """One line and exit 2 for a ``--sim`` clip that cannot be drawn."""
    if args.frames < 2:
        ap.error(f"--frames {args.frames}: expected at least 2 frames")
    if not 0.0 < args.fps <= 60.0:
        ap.error(f"--fps {args.fps}: expected a rate in (0, 60]")
    if not 0.0 <= args.standing <= 1.0:
        ap.error(f"--standing {args.standing}: expected a share in [0, 1]")
    if not 0.0 <= args.speed_scale <= 1.0:
        ap.error(f"--speed-scale {args.speed_scale}: expected a factor in [0, 1]")


def people_mix(text: str) -> tuple[tuple[int, ...], bool]:
    """``LO-HI`` (uniform counts) or ``A,B,C`` (one of the listed counts)."""
    try:
        if "-" in text:
            lo, hi = (int(v) for v in text.split("-"))
            if not 1 <= lo <= hi:
                raise ValueError
            return (lo, hi), False
        counts = tuple(int(v) for v in text.split(","))
        if not counts or min(counts) < 1:
            raise ValueError
        return counts, True
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--people {text!r}: expected LO-HI or a list A,B,C of counts >= 1"
        ) from None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=48)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bootstrap", type=int, default=20)
    ap.add_argument("--clip", action="store_true")
    ap.add_argument("--poses", type=Path, help="poses of the example clip (mtvideo poses -o)")
    ap.add_argument("--ratios", action="store_true")
    ap.add_argument("--timing", action="store_true", help="CPU seconds on 40 and 600 frames")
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
    ap.add_argument("--lens-bic", action="store_true",
                    help="the lens only where BIC prefers it (people.LENS_BIC)")  # fmt: skip
    ap.add_argument("--k1-prior-sd", type=float,
                    help="ablation: the lens prior's spread (people.K1_PRIOR_SD)")  # fmt: skip
    ap.add_argument("--face-sd", type=float,
                    help="refit: the head-offset prior spread (people.FACE_SD)")  # fmt: skip
    ap.add_argument("--k1-max", type=float, help="refit: the largest fitted k1 (people.K1_MAX)")
    ap.add_argument("--stature-prior", choices=("mixture", "mixture-soft-l1", "gauss"),
                    help="ablation: the statures' prior rows (stature_prior.FORM)")  # fmt: skip
    ap.add_argument(
        "--no-facing",
        action="store_true",
        help="ablation: no facing direction of their own for the people who stand",
    )
    ap.add_argument("--no-motion", action="store_true",
                    help="ablation: no steady-walking cue (people.USE_MOTION)")  # fmt: skip
    ap.add_argument("--motion-form", choices=("speed", "accel"),
                    help="the steady-walking residual (motion.FORM; turns the cue on)")  # fmt: skip
    ap.add_argument("--motion-spread", action="store_true",
                    help="the steady-walking spreads on ETH/UCY (--eth-ucy)")  # fmt: skip
    ap.add_argument("--sim", type=int, default=0, help="generalization test: N tilted cameras")
    ap.add_argument("--people", type=people_mix, default=people_mix("5-40"),
                    help="--sim crowd sizes: LO-HI or A,B,C (default 5-40)")  # fmt: skip
    ap.add_argument("--level", type=int, default=20, help="--sim: level cameras added")
    ap.add_argument("--frames", type=int, default=40, help="--sim: frames of each clip")
    ap.add_argument("--fps", type=float, default=2.0, help="--sim: the clips' frame rate")
    ap.add_argument(
        "--standing",
        type=float,
        default=STANDING_FRACTION,
        help="--sim: share of people who stand still (default %(default)s)",
    )
    ap.add_argument(
        "--speed-scale",
        type=float,
        default=1.0,
        help="--sim: factor on the walkers' displacements (below 1: slow walkers)",
    )
    ap.add_argument("--lens-fraction", type=float, default=0.5,
                    help="--sim: share of cameras with a barrel lens")  # fmt: skip
    ap.add_argument("--workers", type=int, default=2, help="--sim: processes (at most 2)")
    ap.add_argument("--eth-ucy", type=Path, default=ROOT.parent / "shared" / "data" / "eth_ucy")
    ap.add_argument("--jsonl", type=Path, help="--sim: write the per-camera rows here")
    ap.add_argument("--table", type=Path, help="print the --sim table from a --jsonl file")
    ap.add_argument(
        "--scene-lines",
        nargs="?",
        const="all",
        default="",
        choices=["all", "vertical"],
        help="--sim: give every camera a scene of straight edges (0-20 vertical structures, "
        "ground lines and clutter; mtvideo.synth.scene_lines); --clip: read the clip's own "
        "edges; 'vertical': fit only the vertical edges, not the straightness of long ones",
    )
    ap.add_argument(
        "--switch-off",
        action="append",
        default=[],
        choices=EFFECTS,
        metavar="EFFECT",
        help="--sim: switch a simulated effect off, for the error budget (repeatable; "
        f"{', '.join(EFFECTS)}: benchmarks/sim_effects.py)",
    )
    ap.add_argument(
        "--edge-tilt-sd",
        type=float,
        default=0.3,
        help="--sim --scene-lines: each vertical structure's tilt off plumb (degrees, one spread; "
        "the fit assumes 0.3); larger: edges less precise than the fit takes them to be",
    )
    ap.add_argument(
        "--principal-sd",
        type=float,
        default=0.0,
        help="--sim: offset each camera's principal point from the image centre by this "
        "spread (share of the width and of the height; real calibrations: a few per cent)",
    )
    ap.add_argument("--fit-intervals", type=Path, nargs="+",
                    help="refit INTERVAL_WIDENING and SHORT_TRACK_S on --jsonl rows")  # fmt: skip
    args = ap.parse_args()
    if args.fit_intervals:
        from calibration_intervals import fit_intervals

        fit_intervals([json.loads(line) for path in args.fit_intervals
                       for line in path.read_text().splitlines() if line])  # fmt: skip
        return
    if args.table:
        sim_table([json.loads(line) for line in args.table.read_text().splitlines() if line])
        return
    if args.k1_prior_sd is not None and not args.k1_prior_sd > 0.0:
        ap.error(f"--k1-prior-sd {args.k1_prior_sd}: expected a spread > 0")
    if args.face_sd is not None and not args.face_sd > 0.0:
        ap.error(f"--face-sd {args.face_sd}: expected a spread > 0")
    if args.k1_max is not None and not 0.0 <= args.k1_max < 0.5:
        ap.error(f"--k1-max {args.k1_max}: expected a bound in [0, 0.5)")
    apply_settings(fit_settings(args))
    if args.motion_spread:
        from calibration_motion import motion_spread

        if not (args.eth_ucy / "students001.txt").is_file():
            ap.error(f"--eth-ucy {args.eth_ucy}: no ETH/UCY scene files there")
        motion_spread(args.eth_ucy)
        return
    if args.sim:
        if not 0.0 <= args.lens_fraction <= 1.0:
            ap.error(f"--lens-fraction {args.lens_fraction}: expected a share in [0, 1]")
        if not (args.eth_ucy / "students001.txt").is_file():
            ap.error(f"--eth-ucy {args.eth_ucy}: no ETH/UCY scene files there")
        check_clip_shape(ap, args)
        sim_table(sim_rows(args))
        return
    if args.timing:
        timing(args.poses, args.seed)
    elif args.ratios:
        ratios(4000, args.seed)
    elif args.kitti_ratios:
        kitti_ratios(args.kitti_ratios)
    elif args.clip:
        if args.poses is None:
            ap.error(
                "--clip needs --poses FILE (from mtvideo poses examples/campus_walk.mp4 -o FILE)"
            )
        clip(args.poses, args.bootstrap, args.scene_lines)
    else:
        summary(simulator_table(args.n, args.seed, args.bootstrap, args.lenses))


if __name__ == "__main__":
    main()
