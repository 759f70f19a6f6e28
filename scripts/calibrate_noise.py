"""Calibrate the simulator's detector model against real keypoints (numbers in docs/synth.md).

Two real sources:

* ``kitti_pifpaf/train.json``: OpenPifpaf keypoints of 331 KITTI pedestrians with the true distance
  and height, so every instance's pixel height ``f·h/z`` is known. The script measures, per
  pixel-height bin, the mean confidence and the missing rate of each keypoint group and the spread
  of left/right limb-length ratios (which grows as people get small: keypoint noise), and compares
  them with the simulator run in a KITTI-like setup (721.5 px focal length, 1242×375, camera 1.65 m
  high and level, the instances' own distances). ``--fit`` tunes the confidence and noise
  parameters by coordinate descent on that comparison (common random numbers) and prints them.
* ``examples/campus_walk.mp4``: YOLO11n-pose (``imgsz=1280``) on consecutive frames; people are
  linked frame to frame by box overlap, and the second temporal difference of the head and torso
  keypoints gives the frame-to-frame keypoint noise ``σ ≈ std(Δ²)/√6`` relative to the box height.

    python scripts/calibrate_noise.py --data ../shared/data [--fit] [--campus-frames 40]
"""

from __future__ import annotations

import argparse
import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from mtvideo.synth.cameras import Cameras, rotation_world_from_cam
from mtvideo.synth.detector_noise import NoiseModel
from mtvideo.synth.generate import SynthSettings, simulate

GROUPS = {
    "face": [0, 1, 2], "ears": [3, 4], "shoulders": [5, 6], "elbows": [7, 8],
    "wrists": [9, 10], "hips": [11, 12], "knees": [13, 14], "ankles": [15, 16],
}  # fmt: skip
BINS = (0.0, 50.0, 80.0, 120.0, 400.0)
PAIRS = {
    "upper_arm": ((5, 7), (6, 8)),
    "forearm": ((7, 9), (8, 10)),
    "thigh": ((11, 13), (12, 14)),
    "shank": ((13, 15), (14, 16)),
}
PRESENT = 0.15  # the project's OpenPifpaf keypoint threshold
KITTI_K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])


def load_kitti(path: Path):
    """xy (N, 17, 2), conf (N, 17), pixel height f·h/z (N,), box height h (N,), distance r (N,)."""
    d = json.loads(path.read_text())["train"]
    kps = np.array([np.asarray(k)[0] for k in d["kps"]])  # (N, 3, 17)
    Y = np.asarray(d["Y"])
    X = np.asarray(d["X"]).reshape(-1, 17, 2)
    # fx from X = 10·K⁻¹[u, v, 1] by least squares (the K list does not line up with instances)
    f = np.array(
        [
            1.0 / np.linalg.lstsq(np.stack([u, np.ones(17)], 1), x / 10, rcond=None)[0][0]
            for u, x in zip(kps[:, 0], X[:, :, 0], strict=True)
        ]
    )
    xy = np.stack([kps[:, 0], kps[:, 1]], -1)
    return xy, kps[:, 2], f * Y[:, 4] / Y[:, 2], Y[:, 4], Y[:, 3]


def stats(xy: np.ndarray, conf: np.ndarray, h_px: np.ndarray, height: np.ndarray) -> dict:
    """Per pixel-height bin: count, mean confidence and missing rate (< PRESENT) per group,
    and the robust spread of log left/right limb-length ratios."""
    out = {}
    for lo, hi in itertools.pairwise(BINS):
        m = (h_px >= lo) & (h_px < hi)
        row = {"n": int(m.sum())}
        c = conf[m]
        for g, ix in GROUPS.items():
            row[f"conf_{g}"] = float(c[:, ix].mean()) if m.any() else np.nan
            row[f"miss_{g}"] = float((c[:, ix] < PRESENT).mean()) if m.any() else np.nan
        logs = []
        for (a, b), (p, q) in PAIRS.values():
            ok = (c[:, [a, b, p, q]] >= PRESENT).all(1)
            la = np.linalg.norm(xy[m][ok, a] - xy[m][ok, b], axis=-1)
            lb = np.linalg.norm(xy[m][ok, p] - xy[m][ok, q], axis=-1)
            good = (la > 0.5) & (lb > 0.5)
            logs.append(np.log(la[good] / lb[good]))
        logs = np.concatenate(logs)
        # robust spread (1.4826·MAD): insensitive to the rare swapped or lost limb
        mad = 1.4826 * np.median(np.abs(logs - np.median(logs))) if len(logs) > 5 else np.nan
        row["limb_lr_spread"] = float(mad)
        # head-to-ankle extent over the pixel height f·h/z: its spread reflects scale errors
        head = np.where(c[:, :5] >= PRESENT, xy[m][:, :5, 1], np.nan)
        ok = (c[:, 15:17] >= PRESENT).all(1) & (c[:, :5] >= PRESENT).any(1)
        ext = (xy[m][ok, 15:17, 1].mean(1) - np.nanmean(head[ok], 1)) / h_px[m][ok]
        ext_ok = ext > 0.3
        ext = np.log(ext[ext_ok])
        row["extent_median"] = float(np.exp(np.median(ext))) if len(ext) > 5 else np.nan
        row["extent_spread"] = (
            float(1.4826 * np.median(np.abs(ext - np.median(ext)))) if len(ext) > 5 else np.nan
        )
        # the same extent in metres at the true distance (E·z/f): what a localizer relies on
        row["extent_m_median"] = (
            float(np.median(np.exp(ext) * height[m][ok][ext_ok])) if len(ext) > 5 else np.nan
        )
        out[f"{lo:.0f}-{hi:.0f}px"] = row
    return out


def simulate_kitti_like(noise: NoiseModel, r: np.ndarray, seed: int = 0, reps: int = 8):
    """One detected frame per simulated person, KITTI-like camera, the given distances."""
    rng = np.random.default_rng(seed)
    m = len(r) * reps
    T = 10
    yaw = np.repeat(rng.uniform(-np.pi, np.pi, (m, 1)), T, 1)
    R = rotation_world_from_cam(yaw, np.zeros((m, T)), np.zeros((m, T)))
    c = np.zeros((m, T, 3))
    c[..., 2] = 1.65
    cams = Cameras(
        K=np.repeat(KITTI_K[None], m, 0),
        image_size=np.tile([1242, 375], (m, 1)),
        R_world_from_cam=R,
        cam_center=c,
        kind=np.zeros(m, int),
    )
    rr = np.repeat(r, reps) * rng.uniform(0.95, 1.05, m)
    d = np.sqrt(np.maximum(rr**2 - 0.8**2, 1.0))
    settings = SynthSettings(
        noise=noise, real_fraction=0.0, min_valid_steps=1, distance_range=(1.0, 80.0)
    )
    arrays, _ = simulate(rng, m, settings, None, cameras=cams, distance=d)
    valid = arrays["valid"]
    t = np.argmax(valid, axis=1)
    keep = valid.any(1)
    idx = np.flatnonzero(keep)
    kps = arrays["keypoints"][idx, t[idx]]
    z = np.einsum("nji,nj->ni", R[idx, 0], arrays["pos_world"][idx, t[idx]] - c[idx, 0])[:, 2]
    h_px = KITTI_K[1, 1] * arrays["box_size"][idx, 0] / z
    return kps[..., :2], kps[..., 2], h_px, arrays["box_size"][idx, 0]


STABLE = [0, 1, 2, 5, 6, 11, 12]  # head, shoulders, hips: smooth at 7 fps


def jitter(kps: np.ndarray, h: np.ndarray, present: np.ndarray) -> float:
    """Robust per-keypoint noise from second differences over 3 frames: (M, 3, K, 2) keypoints,
    (M,) heights in px, (M, 3, K) present -> 1.4826·MAD(Δ²/h)/√6."""
    d2 = (kps[:, 0] - 2 * kps[:, 1] + kps[:, 2]) / h[:, None, None]
    d2 = d2[present.all(1)].reshape(-1)
    return float(1.4826 * np.median(np.abs(d2)) / np.sqrt(6)) if len(d2) else float("nan")


def simulate_campus_like(noise: NoiseModel, camera_json: Path, seed: int = 0, m: int = 2000):
    """The campus camera (7 fps, 768×576, 7 m high), people 12–36 m away: the jitter statistic."""
    cal = json.loads(camera_json.read_text())
    rng = np.random.default_rng(seed)
    T = 3
    cams = Cameras(
        K=np.repeat(np.asarray(cal["K"])[None], m, 0),
        image_size=np.tile(cal["image_size"], (m, 1)),
        R_world_from_cam=np.broadcast_to(np.asarray(cal["R_world_from_cam"]), (m, T, 3, 3)),
        cam_center=np.broadcast_to(np.asarray(cal["camera_center_world_m"]), (m, T, 3)),
        kind=np.full(m, 3),
    )
    settings = SynthSettings(
        noise=noise,
        real_fraction=0.0,
        steps=T,
        fps=7.0,
        min_valid_steps=1,
        distance_range=(1.0, 80.0),
    )
    d = rng.uniform(12.0, 36.0, m)
    arrays, _ = simulate(rng, m, settings, None, cameras=cams, distance=d)
    ok = arrays["valid"].all(1)
    kps = arrays["keypoints"][ok][:, :, STABLE]
    z = np.einsum(
        "ji,ntj->nti", cams.R_world_from_cam[0, 0], arrays["pos_world"][ok] - cams.cam_center[0, 0]
    )[:, 1, 2]
    h_px = cams.K[0, 1, 1] * arrays["box_size"][ok, 0] / z
    return jitter(kps[..., :2], h_px, kps[..., 2] > 0)


def compare(real: dict, sim: dict) -> float:
    """Squared differences of the confidence/missing statistics plus log-spread mismatch."""
    loss = 0.0
    for b in real:
        w = min(real[b]["n"], 60) / 60
        for g in GROUPS:
            loss += w * (sim[b][f"conf_{g}"] - real[b][f"conf_{g}"]) ** 2
            loss += w * (sim[b][f"miss_{g}"] - real[b][f"miss_{g}"]) ** 2
        for k in ("limb_lr_spread", "extent_spread"):
            if np.isfinite(real[b][k]) and np.isfinite(sim[b][k]):
                loss += 0.5 * w * np.log(sim[b][k] / real[b][k]) ** 2
    return float(loss)


def print_table(real: dict, sim: dict) -> None:
    keys = ["n"] + [f"conf_{g}" for g in GROUPS] + [f"miss_{g}" for g in GROUPS]
    keys += ["limb_lr_spread", "extent_median", "extent_spread", "extent_m_median"]
    print(f"{'statistic':22s}" + "".join(f"{b:>20s}" for b in real))
    print(f"{'':22s}" + "".join(f"{'real':>10s}{'sim':>10s}" for _ in real))
    for k in keys:
        cells = "".join(f"{real[b][k]:10.3f}{sim[b][k]:10.3f}" for b in real)
        print(f"{k:22s}{cells}")


def fit(
    noise: NoiseModel,
    r,
    real,
    campus_jitter: float | None = None,
    camera_json: Path | None = None,
    passes: int = 2,
) -> NoiseModel:
    """Coordinate descent over the confidence parameters (per group) and the noise scale."""

    def loss_of(model):
        loss = compare(real, stats(*simulate_kitti_like(model, r, seed=1, reps=4)))
        if campus_jitter is not None:
            sim_j = simulate_campus_like(model, camera_json, seed=1, m=1500)
            loss += 1.0 * np.log(sim_j / campus_jitter) ** 2
        return loss

    best = loss_of(noise)
    for _ in range(passes):
        for ix in GROUPS.values():
            for field, factors in (
                ("c_max", (0.85, 0.93, 1.07, 1.15)),
                ("h50", (0.7, 0.85, 1.2, 1.4)),
            ):
                for fac in factors:
                    vals = list(getattr(noise, field))
                    for i in ix:
                        vals[i] = min(vals[i] * fac, 1.0) if field == "c_max" else vals[i] * fac
                    cand = replace(noise, **{field: tuple(round(v, 3) for v in vals)})
                    loss = loss_of(cand)
                    if loss < best:
                        best, noise = loss, cand
        for field, factors in (
            ("noise_rel", (0.5, 0.7, 0.85, 1.2, 1.4)),
            ("noise_abs_px", (0.5, 2.0)),
            ("low_conf_gain", (0.0, 0.5, 2.0)),
            ("scale_jitter", (0.5, 0.75, 1.33, 2.0)),
            ("face_back_floor", (0.5, 2.0, 4.0)),
            ("occluder_prob", (0.5, 2.0)),
            ("conf_noise", (0.7, 1.3)),
            ("quality_sigma", (0.6, 1.5)),
        ):
            for fac in factors:
                value = getattr(noise, field) * fac if fac else 0.0
                if field == "low_conf_gain" and getattr(noise, field) == 0.0:
                    value = 0.5 * fac
                cand = replace(noise, **{field: round(value, 4)})
                loss = loss_of(cand)
                if loss < best:
                    best, noise = loss, cand
        print(f"fit pass: loss {best:.4f}")
    return noise


def campus_yolo(video: Path, weights: Path, frames: int) -> dict:
    """YOLO11n-pose on the first ``frames`` frames: confidence stats and temporal keypoint noise."""
    import cv2
    from ultralytics import YOLO

    model = YOLO(str(weights))
    cap = cv2.VideoCapture(str(video))
    dets = []
    for _ in range(frames):
        ok, img = cap.read()
        if not ok:
            break
        res = model.predict(img, imgsz=1280, verbose=False, device="cpu")[0]
        dets.append((res.boxes.xyxy.numpy(), res.keypoints.data.numpy()))
    conf = np.concatenate([k[..., 2] for _, k in dets])
    boxes = np.concatenate([b for b, _ in dets])
    h_box = boxes[:, 3] - boxes[:, 1]
    out = {
        "frames": len(dets),
        "people": len(conf),
        "box_height_px": np.percentile(h_box, [10, 50, 90]).round(1).tolist(),
    }
    for g, ix in GROUPS.items():
        out[f"conf_{g}"] = float(conf[:, ix].mean())
        out[f"miss_{g}@0.5"] = float((conf[:, ix] < 0.5).mean())
    # link people frame to frame by box IoU, then second differences of stable keypoints
    stable = STABLE
    d2 = []
    for f in range(1, len(dets) - 1):
        trip = []
        for j, box in enumerate(dets[f][0]):
            prev = _match(box, dets[f - 1][0])
            nxt = _match(box, dets[f + 1][0])
            if prev is not None and nxt is not None:
                trip.append(
                    (dets[f - 1][1][prev], dets[f][1][j], dets[f + 1][1][nxt], box[3] - box[1])
                )
        for a, b, c, h in trip:
            ok = (a[stable, 2] > 0.5) & (b[stable, 2] > 0.5) & (c[stable, 2] > 0.5)
            d = (a[stable, :2] - 2 * b[stable, :2] + c[stable, :2])[ok] / h
            d2.append(d.reshape(-1))
    d2 = np.concatenate(d2) if d2 else np.zeros(0)
    # robust std (MAD) against identity switches, then /sqrt(6) for a second difference
    out["temporal_pairs"] = len(d2)
    if len(d2):
        out["noise_rel_from_jitter"] = float(1.4826 * np.median(np.abs(d2)) / np.sqrt(6))
    return out


def _match(box, boxes, min_iou: float = 0.5):
    if len(boxes) == 0:
        return None
    x1 = np.maximum(box[0], boxes[:, 0])
    y1 = np.maximum(box[1], boxes[:, 1])
    x2 = np.minimum(box[2], boxes[:, 2])
    y2 = np.minimum(box[3], boxes[:, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area = lambda b: (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])  # noqa: E731
    iou = inter / (area(box) + area(boxes) - inter)
    j = int(np.argmax(iou))
    return j if iou[j] >= min_iou else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("..") / "shared" / "data")
    ap.add_argument("--fit", action="store_true", help="tune the parameters and print them")
    ap.add_argument("--campus", type=Path, default=Path("examples") / "campus_walk.mp4")
    ap.add_argument("--campus-frames", type=int, default=0, help="0: skip the YOLO part")
    ap.add_argument(
        "--weights",
        type=Path,
        default=Path(".venv") / "share" / "mtvideo" / "weights" / "yolo11n-pose.pt",
    )
    ap.add_argument("--campus-json", type=Path, help="cache of the YOLO numbers (read/write)")
    ap.add_argument("--json", type=Path, help="write all numbers here")
    args = ap.parse_args()

    xy, conf, h_px, height, r = load_kitti(args.data / "kitti_pifpaf" / "train.json")
    real = stats(xy, conf, h_px, height)
    noise = NoiseModel()
    camera_json = args.campus.with_name("campus_walk.camera.json")
    campus = None
    if args.campus_json and args.campus_json.is_file():
        campus = json.loads(args.campus_json.read_text())
    elif args.campus_frames:
        campus = campus_yolo(args.campus, args.weights, args.campus_frames)
        if args.campus_json:
            args.campus_json.write_text(json.dumps(campus, indent=1))
    target = campus["noise_rel_from_jitter"] if campus else None
    if args.fit:
        noise = fit(noise, r, real, target, camera_json)
        print("fitted:", noise)
    sim = stats(*simulate_kitti_like(noise, r, seed=2))
    print(f"KITTI OpenPifpaf (real, {len(conf)} instances) vs simulator (KITTI-like rig)")
    print_table(real, sim)
    print(f"loss {compare(real, sim):.4f}")
    result = {"kitti_real": real, "kitti_sim": sim, "noise_model": noise.__dict__}
    if campus:
        campus["sim_noise_rel_from_jitter"] = simulate_campus_like(noise, camera_json, seed=2)
        print("campus_walk YOLO11n-pose:", json.dumps(campus, indent=1))
        result["campus_yolo"] = campus
    if args.json:
        args.json.write_text(json.dumps(result, indent=1, default=float))


if __name__ == "__main__":
    main()
