"""Feet first or feet and network, under a self-calibrated camera: the choice of
``mtvideo.pipeline.fusion.NET_WITH_ESTIMATED_CAMERA``, decided on the simulator.

    python benchmarks/feet_first.py [--cameras 120] [--seed 1] [--workers 2] [--fit-camera-share]
                                    [--scene-lines] [--principal-sd 0.015]

Each camera of the generalization test's mix (:func:`mtvideo.synth.crowd.draw_cameras`: FOV
30–90°, height 3–15 m, pitch 5–45°, roll −5…5°, a barrel lens on half of them, 5–40 real ETH/UCY
walkers through the detector model, 40 frames at 2 fps) is self-calibrated by
:func:`~mtvideo.calibration.self_calibrate` as a run without a camera file does it (its default
bootstrap, the estimated camera with its spread). Its people are then placed by the pipeline's
own trajectory stage (:class:`~mtvideo.pipeline.localize.TrajectoryStage`, the shipped OpenPifpaf
localizer, 2 Hz keypoint windows of each person, the tracker's padded boxes) twice: feet first
(the feet alone wherever they are seen) and with the network fused. The true positions are moved
into the estimated camera's self frame as ``evaluate-trajectories --camera-truth`` does
(:func:`~mtvideo.calibration.geometry.to_self_frame`, Y along the true ray through the image
centre). Scored: the BEV error (each camera's median, then the median and p90 over the cameras;
and over every placed person), the relative error of the ground distance from the camera, and
that of the distance between two people in the same frame (free of the frame's yaw and origin).
Cameras whose self-calibration falls back to the default camera are counted, not scored: there
the camera has no spread and both policies fuse alike.

The same placements score ``loc_sigma_m`` (the share of BEV errors within its ln 2, 0.5 when
honest) with the camera's share of b as it was (factor 1) and as shipped
(:data:`~mtvideo.pipeline.fusion.CAMERA_SHARE_SCALE`): the stage also gives each person's b
without the camera's spread, so any factor's b follows from the same run
(:func:`~mtvideo.pipeline.fusion.scale_camera_share`). ``--fit-camera-share`` prints the factor
that makes feet first's coverage 0.5 on the run; a line compares each camera's tilt and height
errors with their spreads, and the linear ground-distance error they make together with the one
their spreads claim.

The true positions come from the simulator's own draw: :func:`real_crowd` is run with its
``simulate`` wrapped to keep the ground positions it drew, and each detected person is matched to
its walker and step by its keypoints (the same float32 values the crowd hands out).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ("feet first", "feet + network")
_MT = None  # the shipped model, loaded once per worker process


@contextlib.contextmanager
def recording_positions() -> Iterator[list[tuple[np.ndarray, np.ndarray]]]:
    """Within the block, every draw of :func:`mtvideo.synth.crowd.real_crowd` keeps its kept
    people's keypoints (m, T, 17, 3) and true ground positions (m, T, 2), in draw order."""
    from mtvideo.synth import crowd

    kept: list[tuple[np.ndarray, np.ndarray]] = []
    original = crowd.simulate

    def simulate(*args, **kwargs):
        arrays, keep = original(*args, **kwargs)
        kept.append((arrays["keypoints"][keep], arrays["pos_world"][keep, :, :2]))
        return arrays, keep

    crowd.simulate = simulate
    try:
        yield kept
    finally:
        crowd.simulate = original


def crowd_with_truth(rng: np.random.Generator, cam, eth_ucy: str):
    """A :func:`real_crowd` and, keyed by each person's keypoint bytes, (walker, true ground
    position in the true camera's world); None when the camera sees no crowd."""
    from mtvideo.synth import crowd as synth_crowd

    with recording_positions() as kept:
        crowd = synth_crowd.real_crowd(rng, cam, eth_ucy)
    if crowd is None:
        return None, {}
    kps = np.concatenate([k for k, _ in kept])[: cam.n_people]
    pos = np.concatenate([p for _, p in kept])[: cam.n_people]
    kps = synth_crowd._distort(kps, crowd.camera.K, cam.k1)  # as real_crowd hands them out
    truth = {
        kps[i, s].astype(np.float32).tobytes(): (i, pos[i, s].astype(np.float64))
        for i in range(len(kps))
        for s in range(kps.shape[1])
    }
    return crowd, truth


def estimated_camera(result, size):
    """The self-calibrated camera with its spread, as the pipeline builds it."""
    from mtvideo.pipeline.self_calibration import camera_with_spread

    return camera_with_spread(result, size)


def stages(camera, share_scale: float | None = None, policies: tuple[str, ...] = POLICIES):
    """The pipeline's trajectory stage under ``camera``, once per policy of ``policies``;
    ``share_scale`` for another factor on the camera's share of b than the shipped one."""
    from mtvideo.pipeline.fusion import FeetModel
    from mtvideo.pipeline.localize import GroundHistory, TrajectoryStage
    from mtvideo.pipeline.settings import ModelSettings

    m = ModelSettings()
    out = []
    for net in (p == POLICIES[1] for p in policies):
        gap, forget = m.history_max_gap_s, m.history_forget_s
        positions = GroundHistory(2.0, gap, forget, _MT.obs_len, _MT.step_s)
        feet = FeetModel(net_with_estimated_camera=net)
        if share_scale is not None:
            feet = replace(feet, camera_share_scale=share_scale)
        out.append(TrajectoryStage(_MT, camera, True, positions, feet))
    return out


def frame_windows(history, camera, people, ids, time_s: float, threshold: float, padding=None):
    """What the pipeline hands the trajectory stage for one frame: its people's boxes (the
    tracker's padding), and each person's keypoint window (undistorted, the model's keypoint
    rule applied) from ``history``, which this frame's keypoints join first."""
    from mtvideo.pose.rule import kept_keypoints
    from mtvideo.tracking.types import Poses

    poses = Poses.from_people(people, padding)
    und = poses.keypoints.copy()
    und[..., :2] = camera.undistort_pixels(poses.keypoints[..., :2])
    und[~kept_keypoints(poses.keypoints[..., 2], threshold)] = 0.0
    for tid, k in zip(ids, und, strict=True):
        history.add(int(tid), time_s, k)
    wins = [history.window(int(tid), time_s) for tid in ids]
    return poses, np.stack([w for w, _ in wins]), np.array([n for _, n in wins], np.int64)


def placements(
    crowd,
    truth: dict,
    camera,
    share_scale: float | None = None,
    policies: tuple[str, ...] = POLICIES,
) -> list[tuple[np.ndarray, list[tuple]]]:
    """Per frame: the true positions (N, 2) of its people and each policy's placement (of
    ``policies``, in that order), as (N, 2) positions, their (N,) Laplace scale ``loc_sigma_m``
    and that b without the camera's spread."""
    from mtvideo.pipeline.history import TrackHistory
    from mtvideo.pipeline.settings import ModelSettings
    from mtvideo.pose.base import model_keypoint_threshold

    threshold = model_keypoint_threshold("openpifpaf")
    m = ModelSettings()
    history = TrackHistory(2.0, m.history_max_gap_s, m.history_forget_s, _MT.obs_len, _MT.step_s)
    both = stages(camera, share_scale, policies)
    out = []
    for time_s, people in crowd.frames:
        if not people:
            continue
        found = [truth[np.asarray(p.keypoints, np.float32).tobytes()] for p in people]
        ids = np.array([i for i, _ in found])
        poses, windows, lengths = frame_windows(history, camera, people, ids, time_s, threshold)
        placed = [stage._place(windows, lengths, poses.boxes)[:3] for stage in both]
        out.append((np.array([xy for _, xy in found]), placed))
    return out


def errors(frames, true_cam, axis_px) -> dict[str, dict[str, np.ndarray]]:
    """Each policy's BEV errors (m), relative ground-distance errors, relative errors of the
    distance between two people of a frame, each person's ``loc_sigma_m`` (``b``), that b without
    the camera's spread (``b_noise``) and true ground distance (``dist``), over all of the
    camera's placed people."""
    from mtvideo.calibration.geometry import to_self_frame

    keys = ("bev", "range", "pair", "b", "b_noise", "dist")
    out = {p: {k: [] for k in keys} for p in POLICIES}
    for truth_world, placed in frames:
        truth = to_self_frame(true_cam, truth_world, axis_px)
        i, j = np.triu_indices(len(truth), 1)
        true_pair = np.linalg.norm(truth[i] - truth[j], axis=1)
        for policy, (xy, b, b_noise) in zip(POLICIES, placed, strict=True):
            e = out[policy]
            e["bev"].append(np.linalg.norm(xy - truth, axis=1))
            e["b"].append(np.asarray(b, np.float64))
            e["b_noise"].append(np.asarray(b_noise, np.float64))
            r_true = np.linalg.norm(truth, axis=1)
            e["dist"].append(r_true)
            e["range"].append(np.linalg.norm(xy, axis=1) / r_true - 1.0)
            pair = np.linalg.norm(xy[i] - xy[j], axis=1)
            e["pair"].append(np.abs(pair / np.maximum(true_pair, 1e-6) - 1.0))
    return {p: {k: np.concatenate(v) for k, v in e.items()} for p, e in out.items()}


def calibrated_crowd(job) -> tuple:
    """One camera drawn and self-calibrated: its row (``ok`` and the fallback's reason), the
    drawn camera (redrawn where the first saw no crowd), the crowd, its truth
    (:func:`crowd_with_truth`), the calibration's result and the estimated camera (None where
    it fell back)."""
    global _MT
    from mtvideo.calibration import self_calibrate
    from mtvideo.synth.crowd import draw_cameras

    index, seed, cam, eth_ucy, *rest = job
    with_lines = bool(rest and rest[0])
    principal_sd = float(rest[1]) if len(rest) > 1 else 0.0
    if principal_sd:  # as benchmarks/calibration.py --principal-sd: a generator of its own
        offset = np.random.default_rng([seed, index, 11]).normal(0.0, principal_sd, 2)
        cam = replace(cam, principal_offset=(float(offset[0]), float(offset[1])))
    if _MT is None:
        import torch

        from mtvideo.model import load_model

        torch.set_num_threads(1)
        _MT = load_model(None, device="cpu", backend="openpifpaf")
    rng = np.random.default_rng([seed, index])
    crowd, truth = crowd_with_truth(rng, cam, eth_ucy)
    redraws = 0
    while crowd is None and redraws < 20:
        redraws += 1
        redraw = np.random.default_rng([seed, index, redraws])
        cam = replace(
            draw_cameras(redraw, 1, (cam.n_people,), True, 0.5)[0],
            principal_offset=cam.principal_offset,
        )
        crowd, truth = crowd_with_truth(rng, cam, eth_ucy)
    row = {"index": index, "pitch": cam.pitch_deg, "people": cam.n_people, "k1": cam.k1}
    if crowd is None:
        return {**row, "ok": False, "reason": "no crowd in view"}, cam, None, {}, None, None
    lines = None
    if with_lines:  # a scene of its own generator, as benchmarks/calibration.py --sim draws it
        from mtvideo.synth.scene_lines import scene_segments

        line_rng = np.random.default_rng([seed, index, 7])
        lines = scene_segments(line_rng, crowd.camera, n_vertical=int(line_rng.integers(0, 21)))
    result = self_calibrate(crowd.frames, crowd.image_size, fps=2.0, lines=lines)
    row.update(ok=bool(result.ok), reason=result.reason)
    camera = estimated_camera(result, crowd.image_size) if result.ok else None
    return row, cam, crowd, truth, result, camera


def camera_case(job) -> dict:
    """One camera: draw, self-calibrate, place both ways, score."""
    row, cam, crowd, truth, result, camera = calibrated_crowd(job)
    if camera is None:
        return row
    frames = placements(crowd, truth, camera)
    axis_px = (float(camera.K[0, 2]), float(camera.K[1, 2]))
    row["errors"] = errors(frames, crowd.camera, axis_px)
    row["hfov_err_%"] = 100.0 * (result.estimate["hfov_deg"] / cam.hfov_deg - 1.0)
    est, sd = result.estimate, result.spread
    row["tilt"] = (est["pitch_deg"] - cam.pitch_deg, sd.get("pitch_deg") or math.nan)
    height_sd = sd.get("height_m") or math.nan
    row["height"] = (math.log(est["height_m"] / cam.height_m), height_sd / est["height_m"])
    row["camera_height_m"] = float(est["height_m"])
    return row


def rescaled_b(e: dict, scale: float) -> np.ndarray:
    """The b of ``e``'s people with the camera's share scaled by ``scale`` instead of the
    shipped factor (whose b the run holds)."""
    from mtvideo.pipeline.fusion import CAMERA_SHARE_SCALE, scale_camera_share

    raw = scale_camera_share(e["b"], e["b_noise"], 1.0 / CAMERA_SHARE_SCALE)
    return scale_camera_share(raw, e["b_noise"], scale)


def coverage(rows: list[dict], policy: str, scale: float) -> float:
    """The share of every placed person's BEV error within ln 2 · b, the camera's share of b
    scaled by ``scale``."""
    inside = [
        r["errors"][policy]["bev"] <= math.log(2.0) * rescaled_b(r["errors"][policy], scale)
        for r in rows
    ]
    return float(np.mean(np.concatenate(inside)))


def fit_camera_share(rows: list[dict], policy: str = POLICIES[0]) -> float:
    """The factor on the camera's share of b that makes ``policy``'s coverage 0.5 (bisection:
    the coverage grows with the factor)."""
    lo, hi = 0.0, 2.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if coverage(rows, policy, mid) < 0.5 else (lo, mid)
    return 0.5 * (lo + hi)


def share_check(rows: list[dict]) -> None:
    """Why the quadrature sum is too wide: each camera's tilt and height errors against their
    spreads (median |z| is 0.674 for an honest Gaussian spread), their correlation, and the
    ground-distance error they make together, d·δlnH − (d² + H²)/H · δtilt at each person's
    true distance d, against the quadrature sum of their spreads (median 0.674 if independent)."""
    rows = [r for r in rows if np.isfinite([r["tilt"][1], r["height"][1]]).all()]
    zt = np.array([r["tilt"][0] / r["tilt"][1] for r in rows])
    zh = np.array([r["height"][0] / r["height"][1] for r in rows])
    ratio, flipped = [], []
    for r in rows:
        d, h = r["errors"][POLICIES[0]]["dist"], r["camera_height_m"]
        g = (d**2 + h**2) / h
        claimed = np.hypot(g * math.radians(r["tilt"][1]), d * r["height"][1])
        ratio.append(np.abs(d * r["height"][0] - g * math.radians(r["tilt"][0])) / claimed)
        flipped.append(np.abs(d * r["height"][0] + g * math.radians(r["tilt"][0])) / claimed)
    print(f"\ncamera errors / spreads, median |z|: tilt {np.median(np.abs(zt)):.3f}, height "
          f"{np.median(np.abs(zh)):.3f}; correlation of the two z {np.corrcoef(zt, zh)[0, 1]:+.2f}"
          "; "
          "their distance error / quadrature of their spreads, every person: median "
          f"{np.median(np.concatenate(ratio)):.3f} (height error's sign flipped: "
          f"{np.median(np.concatenate(flipped)):.3f}; 0.674 if independent)")  # fmt: skip


def q(values, digits: int = 2, scale: float = 1.0) -> str:
    """``median / p90`` of ``values``."""
    v = scale * np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not len(v):
        return "–"
    return f"{np.median(v):.{digits}f} / {np.percentile(v, 90):.{digits}f}"


def table(rows: list[dict]) -> None:
    """Both policies on the calibrated cameras: per-camera medians, then over the cameras."""
    from mtvideo.pipeline.fusion import CAMERA_SHARE_SCALE

    ok = [r for r in rows if r["ok"]]
    print(f"\n{len(ok)} of {len(rows)} cameras self-calibrated "
          "(the rest fell back to the default camera, where both policies fuse alike)")  # fmt: skip
    print("\n| policy | BEV error m, per camera: median / p90 | BEV error m, every person: "
          "median / p90 | |distance error| %, per camera | pair distance error %, per camera "
          "| cameras where it has the lower BEV median | BEV error <= ln2 · loc_sigma_m, every "
          f"person (0.5: honest), camera's share × 1 / × {CAMERA_SHARE_SCALE} (shipped) "
          "|")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    med = {p: np.array([np.median(r["errors"][p]["bev"]) for r in ok]) for p in POLICIES}
    for p, other in zip(POLICIES, POLICIES[::-1], strict=True):
        rng_err = [np.median(np.abs(r["errors"][p]["range"])) for r in ok]
        pair = [np.median(r["errors"][p]["pair"]) for r in ok if len(r["errors"][p]["pair"])]
        every = np.concatenate([r["errors"][p]["bev"] for r in ok])
        wins = int(np.sum(med[p] < med[other]))
        before, after = coverage(ok, p, 1.0), coverage(ok, p, CAMERA_SHARE_SCALE)
        print(f"| {p} | {q(med[p])} | {q(every)} | {q(rng_err, 1, 100)} | {q(pair, 1, 100)} "
              f"| {wins} of {len(ok)} | {before:.3f} / {after:.3f} |")  # fmt: skip
    bias = {p: np.median([np.median(r["errors"][p]["range"]) for r in ok]) for p in POLICIES}
    print("\nmedian signed distance error over the cameras (+: too far): "
          + ", ".join(f"{p} {100 * b:+.1f} %" for p, b in bias.items()))  # fmt: skip
    ratio = med[POLICIES[1]] / np.maximum(med[POLICIES[0]], 1e-9)
    print(f"per camera, BEV median of {POLICIES[1]} / {POLICIES[0]}: median {np.median(ratio):.3f}")
    share_check(ok)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cameras", type=int, default=120, help="tilted cameras drawn (>= 1)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2, help="processes (at most 2)")
    ap.add_argument("--eth-ucy", type=Path, default=ROOT.parent / "shared" / "data" / "eth_ucy")
    ap.add_argument(
        "--fit-camera-share",
        action="store_true",
        help="print the factor on the camera's share of loc_sigma_m that makes feet first's "
        "coverage 0.5 on this run (CAMERA_SHARE_SCALE)",
    )
    ap.add_argument(
        "--scene-lines",
        action="store_true",
        help="give every camera a scene of straight edges (0-20 vertical structures, "
        "mtvideo.synth.scene_lines) that the self-calibration reads, as the pipeline does",
    )
    ap.add_argument(
        "--principal-sd",
        type=float,
        default=0.0,
        help="offset each camera's principal point from the image centre by this spread (share "
        "of the width and of the height), as benchmarks/calibration.py --principal-sd does",
    )
    args = ap.parse_args()
    if args.cameras < 1:
        ap.error(f"--cameras {args.cameras}: expected at least 1")
    if not (args.eth_ucy / "students001.txt").is_file():
        ap.error(f"--eth-ucy {args.eth_ucy}: no ETH/UCY scene files there")
    from mtvideo.synth.crowd import draw_cameras

    cams = draw_cameras(np.random.default_rng(args.seed), args.cameras, (5, 40), False, 0.5)
    jobs = [(i, args.seed, c, str(args.eth_ucy), args.scene_lines, args.principal_sd)
            for i, c in enumerate(cams)]  # fmt: skip
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, min(2, args.workers))) as pool:
        for row in pool.map(camera_case, jobs):
            rows.append(row)
            line = f"{row['index']:4d} pitch {row['pitch']:5.1f} ppl {row['people']:2d} "
            if row["ok"]:
                line += f"fov {row['hfov_err_%']:+6.1f} % | " + " | ".join(
                    f"{p} {np.median(row['errors'][p]['bev']):5.2f} m" for p in POLICIES
                )
            else:
                line += f"fell back: {row['reason'][:60]}"
            print(line, flush=True)
    print(f"\n{len(rows)} cameras in {time.perf_counter() - t0:.0f} s wall, seed {args.seed}")
    if any(r["ok"] for r in rows):
        table(rows)
        if args.fit_camera_share:
            share = fit_camera_share([r for r in rows if r["ok"]])
            print(
                f"\nCAMERA_SHARE_SCALE refitted on this run (feet first, coverage 0.5): {share:.3f}"
            )
    else:
        print("no camera self-calibrated: nothing to compare")


if __name__ == "__main__":
    main()
