"""Which predictor under a self-calibrated camera: MT's Transformer, constant velocity or Kalman,
each run by the pipeline's own trajectory stage, on the simulator's cameras: the evidence that
kept ``--predictor mt`` the default without a camera file (docs/model.md).

    python benchmarks/prediction_selfcal.py [--cameras 40] [--seed 1] [--workers 1] [--jsonl F]
    python benchmarks/prediction_selfcal.py --scale-check [--seed 1]

Each camera of the generalization test's mix (:func:`mtvideo.synth.crowd.draw_cameras`, as in
``benchmarks/calibration.py --sim`` and ``benchmarks/feet_first.py``) films 5–40 real walkers
through the detector model, 60 frames at 2 fps, so that a walker's 8 s in view holds 4 observed and
6 future steps. The walkers come only from ``biwi_eth`` and ``biwi_hotel``: the scenes the shipped
predictor never trained on (it learned from students001/003, uni_examples and crowds_zara03, and
chose its checkpoint on crowds_zara01; docs/model_card.md). The camera is self-calibrated by
:func:`~mtvideo.calibration.self_calibrate` as a run without a camera file does it (its default
linearised bootstrap, about a tenth of the fit's CPU time here: without it the estimate has no
spread and the stage would treat it as a measured camera); its people are then placed and predicted
by :class:`~mtvideo.pipeline.localize.TrajectoryStage` (the shipped OpenPifpaf localizer, the feet,
2 Hz histories, the tracker's padded boxes) once per predictor, under (a) the camera the run would
use (the estimate with its spread, or the level default camera where the fit falls back) and (b)
the true camera. Every prediction whose 6 future steps the walker still walks is scored against the
true positions, moved into the estimated camera's self frame
(:func:`~mtvideo.calibration.geometry.to_self_frame`) for (a) and left in the true world for (b):
ADE over the 6 steps and FDE at 3 s, averaged per camera, then the median over the cameras and on
how many cameras each predictor has the lowest FDE; the same for the people within 40 m of the
camera (the example clip's range). ``--scale-check`` asks whether a scale error alone hurts MT: the
held-out scenes' true windows, scaled, with and without noise.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from feet_first import frame_windows, recording_positions

ROOT = Path(__file__).resolve().parents[1]
PREDICTORS = ("mt", "cv", "kalman")
FRAMES = 60
FPS = 2.0
#: the subsets scored: every prediction, and those of people this near (m, on the ground from
#: the camera's foot; the example clip's people are 14–38 m away)
SUBSETS = ("all", "near")
NEAR_M = 40.0
_MT = None  # the shipped model, loaded once per worker process


@contextlib.contextmanager
def held_out_walkers() -> Iterator[None]:
    """Within the block, :func:`~mtvideo.synth.crowd.real_crowd` draws its walkers from the
    predictor's held-out test scenes only (``DEFAULT_SPLITS["test"]``: biwi_eth, biwi_hotel)."""
    from mtvideo.synth import crowd
    from mtvideo.synth.trajectories import DEFAULT_SPLITS, TrackPool, load_scenes

    original = crowd.track_pool

    def track_pool(eth_ucy: str, span_s: float) -> TrackPool:
        return TrackPool(load_scenes(eth_ucy, DEFAULT_SPLITS["test"]), span_s)

    crowd.track_pool = track_pool
    try:
        yield
    finally:
        crowd.track_pool = original


def crowd_with_future(rng: np.random.Generator, cam, eth_ucy: str):
    """A 60-frame :func:`real_crowd` of held-out walkers, each detected person's (walker, step)
    keyed by its keypoint bytes, and every walker's true ground positions (m, steps, 2) in the
    true camera's world; (None, {}, None) when the camera sees no crowd."""
    from mtvideo.synth import crowd as synth_crowd

    with held_out_walkers(), recording_positions() as kept:
        crowd = synth_crowd.real_crowd(rng, cam, eth_ucy, frames=FRAMES, fps=FPS)
    if crowd is None:
        return None, {}, None
    kps = np.concatenate([k for k, _ in kept])[: cam.n_people]
    pos = np.concatenate([p for _, p in kept])[: cam.n_people].astype(np.float64)
    kps = synth_crowd._distort(kps, crowd.camera.K, cam.k1)  # as real_crowd hands them out
    step_of = {
        kps[i, s].astype(np.float32).tobytes(): (i, s)
        for i in range(len(kps))
        for s in range(kps.shape[1])
    }
    return crowd, step_of, pos


def stages(camera) -> dict:
    """The pipeline's trajectory stage under ``camera``, once per predictor."""
    from mtvideo.pipeline.localize import GroundHistory, TrajectoryStage
    from mtvideo.pipeline.settings import ModelSettings

    m = ModelSettings()
    out = {}
    for name in PREDICTORS:
        gap, forget = m.history_max_gap_s, m.history_forget_s
        positions = GroundHistory(FPS, gap, forget, _MT.obs_len, _MT.step_s)
        out[name] = TrajectoryStage(_MT, camera, m.ground_fusion, positions, m.feet, name)
    return out


def predictions(crowd, step_of: dict, camera) -> list[tuple]:
    """Per frame: the (walker, step) of each person placed (N, 2), whether it was predicted
    (N,), each predictor's predicted positions (N, 6, 2), as the frame stages run them, and the
    people's placed ground positions (N, 2)."""
    from mtvideo.pipeline.history import TrackHistory
    from mtvideo.pipeline.settings import ModelSettings, TrackerSettings
    from mtvideo.pose.base import model_keypoint_threshold

    threshold = model_keypoint_threshold("openpifpaf")
    m = ModelSettings()
    padding = TrackerSettings().box_padding
    history = TrackHistory(FPS, m.history_max_gap_s, m.history_forget_s, _MT.obs_len, _MT.step_s)
    by_name = stages(camera)
    out = []
    for time_s, people in crowd.frames:
        if not people:
            continue
        found = np.array([step_of[np.asarray(p.keypoints, np.float32).tobytes()] for p in people])
        ids = found[:, 0]
        poses, windows, lengths = frame_windows(
            history, camera, people, ids, time_s, threshold, padding
        )
        rows = {n: s(ids, time_s, windows, lengths, poses.boxes) for n, s in by_name.items()}
        predicted = rows[PREDICTORS[0]]["predicted"].astype(bool)
        preds = {n: r["pred"] for n, r in rows.items()}
        out.append((found, predicted, preds, rows[PREDICTORS[0]]["bev"]))
    return out


def summary(errs: dict[str, list[np.ndarray]], placed: list[np.ndarray]) -> dict | None:
    """Mean ADE and FDE of each predictor from its (P, 6) step errors, the count, and the
    placed positions' median BEV error; None without a prediction."""
    if not errs[PREDICTORS[0]]:
        return None
    every = {n: np.concatenate(e) for n, e in errs.items()}
    return {
        "ade": {n: float(e.mean()) for n, e in every.items()},
        "fde": {n: float(e[:, -1].mean()) for n, e in every.items()},
        "n": len(every[PREDICTORS[0]]),
        "bev": float(np.nanmedian(np.concatenate(placed))),
    }


def scores(frames, pos: np.ndarray, to_frame) -> dict[str, dict | None]:
    """Per subset (every prediction; those of people within :data:`NEAR_M` of the camera's foot
    at the last observed step, the example clip's range): each predictor's errors over the
    predictions whose whole future the walker walks (truth ``pos`` moved by ``to_frame``)."""
    horizon = _MT.pred_len
    errs = {k: {n: [] for n in PREDICTORS} for k in SUBSETS}
    placed = {k: [] for k in SUBSETS}
    for found, predicted, preds, bev in frames:
        walker, step = found[:, 0], found[:, 1]
        near = np.linalg.norm(pos[walker, step], axis=1) <= NEAR_M
        bev_err = np.linalg.norm(bev - to_frame(pos[walker, step]), axis=1)
        use = predicted & (step + horizon < pos.shape[1])
        future = step[use, None] + np.arange(1, horizon + 1)  # (M, 6)
        truth = to_frame(pos[walker[use, None], future])  # (M, 6, 2)
        for subset, keep in (("all", np.ones_like(near)), ("near", near)):
            placed[subset].append(bev_err[keep])
            if not (use & keep).any():
                continue
            for name in PREDICTORS:
                err = np.linalg.norm(preds[name][use] - truth, axis=-1)
                errs[subset][name].append(err[keep[use]])
    return {k: summary(errs[k], placed[k]) for k in SUBSETS}


def load_shipped_model() -> None:
    """The shipped model with one torch thread, once per process."""
    global _MT
    if _MT is None:
        import torch

        from mtvideo.model import load_model

        torch.set_num_threads(1)
        _MT = load_model(None, device="cpu", backend="openpifpaf")


def camera_case(job) -> dict:
    """One camera: draw, self-calibrate, predict under the run's camera and the true one."""
    from mtvideo.calibration import self_calibrate
    from mtvideo.calibration.geometry import to_self_frame
    from mtvideo.camera import Camera
    from mtvideo.pipeline.self_calibration import camera_with_spread
    from mtvideo.synth.crowd import draw_cameras

    index, seed, cam, eth_ucy = job
    load_shipped_model()
    rng = np.random.default_rng([seed, index])
    crowd, step_of, pos = crowd_with_future(rng, cam, eth_ucy)
    redraws = 0
    while crowd is None and redraws < 20:
        redraws += 1
        redraw = np.random.default_rng([seed, index, redraws])
        cam = draw_cameras(redraw, 1, (cam.n_people,), True, 0.5)[0]
        crowd, step_of, pos = crowd_with_future(rng, cam, eth_ucy)
    row = {"index": index, "pitch": cam.pitch_deg, "people": cam.n_people, "scores": {}}
    if crowd is None:
        return {**row, "ok": False, "reason": "no crowd in view"}
    result = self_calibrate(crowd.frames, crowd.image_size, fps=FPS)
    row.update(ok=bool(result.ok), reason=result.reason)
    if result.ok:
        run_camera = camera_with_spread(result, crowd.image_size)
    else:  # the pipeline's fallback: the level default camera
        run_camera = Camera.default(crowd.image_size)
    axis_px = (float(run_camera.K[0, 2]), float(run_camera.K[1, 2]))
    true_cam = crowd.camera
    row["scores"]["estimated"] = scores(
        predictions(crowd, step_of, run_camera),
        pos,
        lambda xy: to_self_frame(true_cam, xy, axis_px),
    )
    row["scores"]["true"] = scores(predictions(crowd, step_of, true_cam), pos, lambda xy: xy)
    return row


#: the table's groups: the camera a run without a camera file uses (split by whether the fit
#: held or fell back to the level default camera), and the true camera
GROUPS = (
    ("self-calibrated", "estimated", True),
    ("default camera (fell back)", "estimated", False),
    ("true camera", "true", None),
)


def group_scores(rows: list[dict], kind: str, ok: bool | None, subset: str) -> list[dict]:
    """The per-camera scores of one group (cameras with at least one scored prediction)."""
    picked = [r for r in rows if r["scores"] and (ok is None or r["ok"] is ok)]
    return [r["scores"][kind][subset] for r in picked if r["scores"][kind][subset] is not None]


def table(rows: list[dict], seed: int, subset: str) -> None:
    """Per camera group × predictor: ADE and FDE medians over the cameras, and FDE wins."""
    which = "every person" if subset == "all" else f"people within {NEAR_M:g} m"
    print(
        f"\nseed {seed}, {which}: median over cameras of each camera's mean error (m) over"
        " the predictions whose 6 future steps are walked; wins: cameras where it has the"
        " lowest FDE; placed: median over cameras of the placed positions' median BEV error"
    )
    print("\n| camera | predictor | cameras | predictions | placed m | ADE median | FDE median "
          "| FDE wins |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    notes = []
    for label, kind, ok in GROUPS:
        group = group_scores(rows, kind, ok, subset)
        if not group:
            print(f"| {label} | – | 0 | 0 | – | – | – | – |")
            continue
        fde = np.array([[g["fde"][n] for n in PREDICTORS] for g in group])  # (C, 3)
        ade = np.array([[g["ade"][n] for n in PREDICTORS] for g in group])
        wins = np.bincount(np.argmin(fde, axis=1), minlength=len(PREDICTORS))
        count = sum(g["n"] for g in group)
        placed = np.median([g["bev"] for g in group])
        for j, name in enumerate(PREDICTORS):
            a, f = np.median(ade[:, j]), np.median(fde[:, j])
            print(f"| {label} | {name} | {len(group)} | {count} | {placed:.2f} | {a:.3f} "
                  f"| {f:.3f} | {wins[j]} |")  # fmt: skip
        best = 1 + int(np.argmin(np.median(fde[:, 1:], axis=0)))
        ratio = fde[:, 0] / np.maximum(fde[:, best], 1e-9)
        notes.append(f"{label}: per camera, FDE of mt / {PREDICTORS[best]}: median "
                     f"{np.median(ratio):.3f}, mt lower on {int(np.sum(ratio < 1))} of "
                     f"{len(ratio)}")  # fmt: skip
    print("\n" + "\n".join(notes))


def progress_line(row: dict) -> str:
    """One camera's line: its fit, and each predictor's FDE under both cameras."""
    line = f"{row['index']:4d} pitch {row['pitch']:5.1f} ppl {row['people']:2d} "
    line += "self-cal " if row["ok"] else "fell back "
    for kind in ("estimated", "true"):
        s = row["scores"][kind]["all"] if row["scores"] else None
        if s is None:
            line += f"| {kind}: no prediction "
        else:
            fde = " ".join(f"{n} {s['fde'][n]:5.2f}" for n in PREDICTORS)
            line += f"| {kind} FDE {fde} (n {s['n']}) "
    return line


#: the scale errors of ``--scale-check`` (an estimated camera's distances are a few % off) and
#: the position noise the predictors are given there (m per axis; the predictor is told it)
SCALES = (0.85, 0.93, 1.0, 1.07, 1.15)
SCALE_NOISE_M = (0.0, 0.3)


def scale_check(eth_ucy: Path, seed: int) -> None:
    """Does a scale error alone hurt MT more than the baselines? Every 4 + 6 window of the
    held-out scenes' true tracks, scaled by ``s`` (as an estimated camera's distances are),
    with seeded noise of a known level; FDE at 3 s in the scaled frame, where constant velocity
    is exactly scale-free and any change of MT's error is its own."""
    from mtvideo.pipeline.localize import rule_predictor
    from mtvideo.synth.trajectories import DEFAULT_SPLITS, scene_windows

    load_shipped_model()
    windows = np.concatenate([scene_windows(eth_ucy, sc)[0] for sc in DEFAULT_SPLITS["test"]])
    obs_len = _MT.obs_len
    rules = {n: rule_predictor(n, _MT) for n in PREDICTORS[1:]}
    print(f"\n{len(windows)} true windows of {', '.join(DEFAULT_SPLITS['test'])}; FDE at 3 s (m)"
          " in the scaled frame, mean over the windows\n")  # fmt: skip
    print("| noise m | scale | " + " | ".join(PREDICTORS) + " | mt / kalman |")
    print("|---|---|" + "---|" * (len(PREDICTORS) + 1))
    for noise in SCALE_NOISE_M:
        jitter = np.random.default_rng(seed).normal(0.0, noise, windows[:, :obs_len].shape)
        for scale in SCALES:
            obs = (scale * windows[:, :obs_len] + jitter).astype(np.float32)
            truth = scale * windows[:, -1]
            sigma = np.full(obs.shape[:2], noise, np.float32)
            preds = {"mt": _MT.predict(obs, sigma)} | {n: r(obs) for n, r in rules.items()}
            fde = {
                n: float(np.linalg.norm(p[:, -1] - truth, axis=1).mean()) for n, p in preds.items()
            }
            cells = " | ".join(f"{fde[n]:.3f}" for n in PREDICTORS)
            print(f"| {noise:g} | {scale:g} | {cells} | {fde['mt'] / fde['kalman']:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cameras", type=int, default=40, help="tilted cameras drawn (>= 1)")
    ap.add_argument("--seed", type=int, default=1, help="1 decides, 0 checks")
    ap.add_argument("--workers", type=int, default=1, help="processes (at most 2)")
    ap.add_argument("--scale-check", action="store_true", help="only the scale-error check")
    ap.add_argument("--jsonl", type=Path, help="also write each camera's scores here")
    ap.add_argument("--eth-ucy", type=Path, default=ROOT.parent / "shared" / "data" / "eth_ucy")
    args = ap.parse_args()
    if args.cameras < 1:
        ap.error(f"--cameras {args.cameras}: expected at least 1")
    if not (args.eth_ucy / "biwi_eth.txt").is_file():
        ap.error(f"--eth-ucy {args.eth_ucy}: no ETH/UCY scene files there")
    if args.scale_check:
        scale_check(args.eth_ucy, args.seed)
        return
    from mtvideo.synth.crowd import draw_cameras

    cams = draw_cameras(np.random.default_rng(args.seed), args.cameras, (5, 40), False, 0.5)
    jobs = [(i, args.seed, c, str(args.eth_ucy)) for i, c in enumerate(cams)]
    t0 = time.perf_counter()
    rows = []
    workers = max(1, min(2, args.workers))
    with contextlib.ExitStack() as stack:
        if workers > 1:
            run = stack.enter_context(ProcessPoolExecutor(max_workers=workers)).map
        else:
            run = map
        for row in run(camera_case, jobs):
            rows.append(row)
            print(progress_line(row), flush=True)
    print(f"\n{len(rows)} cameras in {time.perf_counter() - t0:.0f} s wall, seed {args.seed}, "
          f"{sum(r['ok'] for r in rows)} self-calibrated")  # fmt: skip
    if args.jsonl is not None:
        args.jsonl.write_text("".join(json.dumps(r) + "\n" for r in rows))
    for subset in SUBSETS:
        table(rows, args.seed, subset)


if __name__ == "__main__":
    main()
