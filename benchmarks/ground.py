"""Geometric ground localization on a real ``process`` output, scored against 3D ground truth.

Recomputes each row's ground position from the CSV's own boxes and keypoints with
:func:`mtvideo.pipeline.fusion.ground_position` (keypoints through the run's confidence rule and
undistorted, as ``process`` feeds them) and scores, with ``mtvideo evaluate-trajectories``' code:

* ``tool``: the CSV as written;
* ``ankles`` / ``box`` / ``feet``: the ground position from the ankles at Z = 0.1 m, the box
  bottom at Z = 0, or their mean (the default); the tool's position where the feet are not usable;
* ``fused``: the feet fused with the network's own position and ``loc_sigma_m``
  (:func:`fuse_ground`), read from a second run with ``--no-ground-fusion`` (``--net``), whose
  rows must be the same (frame, track) rows; without ``--net``, from the tool's CSV itself.

Prediction columns are the tool's; constant velocity, Kalman and the shipped predictor
(``mt_own``) run on each variant's own 2 Hz positions, on the same rows.

    python benchmarks/ground.py OUT/campus_walk.tracks.csv ../shared/data/clips/campus_walk.gt.txt \
        --camera examples/campus_walk.camera.json [--net NET/campus_walk.tracks.csv] [--json]

The CSV must have the keypoint columns (``mtvideo process ... --keypoints``).

``python benchmarks/ground.py --feetless ../shared/data/kitti_pifpaf/train.json`` compares,
where the feet are not seen (KITTI's people with the ankles, or the knees and ankles, cut off;
and as detected), the shipped localizer, the height prior of ``pipeline/localize.py`` and their
blend out of fold, and fits the blend's constants (``FEETLESS_NET_WEIGHT``, ``PRIOR_FACTOR``,
``FEETLESS_B_REL`` in ``pipeline/fusion.py``).

``python benchmarks/ground.py --clip-feetless examples/campus_walk.mp4 POSES
../shared/data/clips/campus_walk.gt.txt --camera examples/campus_walk.camera.json [--keep 0.7]``
runs ``process`` on the example clip's poses with every box cut to its top 70 % (a check only):
the blend against the network alone. ``python benchmarks/ground.py --yolo-localizer SYNTH_DIR``
scores the shipped file's two localizers on ``mtvideo synth`` data through YOLO's keypoint rule.

``python benchmarks/ground.py --kitti-feet ../shared/data/kitti_pifpaf/train.json`` measures the
box padding against KITTI's 3D boxes and the feet's BEV error for box weights 0…1.

``python benchmarks/ground.py --kitti ../shared/data/kitti_pifpaf/train.json [POSE_STD_DEG]``
checks the ankle path and its uncertainty on real OpenPifpaf keypoints instead (KITTI's level
camera 1.65 m above the road; no boxes there, so the ankles alone, with the keypoints' extent as
the person's height). ``python benchmarks/ground.py --synth`` does the same on the simulator.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mtvideo.camera import Camera
from mtvideo.evaluation.gt3d import read_gt3d
from mtvideo.evaluation.tracks_csv import ToolTracks, read_tracks_csv
from mtvideo.evaluation.trajectories import evaluate_trajectories
from mtvideo.pipeline import fusion


def feet(rows: ToolTracks, camera: Camera, threshold: float, box_weight: float):
    """ground_position of every row, with the box weight set to ``box_weight``."""
    kps = rows.keypoints()
    if kps is None:
        sys.exit(f"{rows.path}: no keypoint columns; rerun `mtvideo process` with --keypoints")
    und = kps.copy()
    und[..., :2] = camera.undistort_pixels(kps[..., :2])
    und[~(kps[..., 2] >= threshold)] = 0.0
    old = fusion.BOX_WEIGHT
    fusion.BOX_WEIGHT = box_weight
    try:
        return fusion.ground_position(camera, und, rows.boxes_xyxy)
    finally:
        fusion.BOX_WEIGHT = old


def with_positions(rows: ToolTracks, xy: np.ndarray, b: np.ndarray) -> ToolTracks:
    cols = dict(rows.columns)
    cols["bev_x_m"], cols["bev_y_m"], cols["loc_sigma_m"] = xy[:, 0], xy[:, 1], b
    return replace(rows, columns=cols)


def kitti(path: Path, pose_std_deg: float = 0.0) -> dict:
    """BEV error and coverage of the ankle path on KITTI (keypoints through the 0.15 rule)."""
    from mtvideo.model.convert import from_kitti_json

    try:  # the backend's own threshold (pose.base after the pipeline refactor)
        from mtvideo.pose.base import model_keypoint_threshold

        threshold = model_keypoint_threshold("openpifpaf")
    except ImportError:
        from mtvideo.pipeline.process import MODEL_KP_THRESHOLD

        threshold = MODEL_KP_THRESHOLD["openpifpaf"]
    data = from_kitti_json(path)
    kps = np.array(data.keypoints[:, 0], np.float64)
    kps[kps[..., 2] < threshold] = 0.0
    truth = np.asarray(data.pos_world)[:, 0, :2]
    errs, bs = [], []
    old = fusion.BOX_WEIGHT
    fusion.BOX_WEIGHT = 0.0
    try:
        for i in range(len(kps)):
            seen = kps[i, :, 2] > 0
            if seen.sum() < 2:
                continue
            u, v = kps[i, seen, 0], kps[i, seen, 1]
            box = np.array([[u.min(), v.min(), u.max(), v.max()]])
            cam = Camera(
                K=np.asarray(data.K[i], np.float64),
                R_world_from_cam=data.R_world_from_cam[i, 0],
                center_world=data.cam_center[i, 0],
            )
            xy, b, ok = fusion.ground_position(cam, kps[i : i + 1], box, pose_std_deg)
            if ok[0]:
                errs.append(float(np.linalg.norm(xy[0] - truth[i])))
                bs.append(float(b[0]))
    finally:
        fusion.BOX_WEIGHT = old
    e, b = np.asarray(errs), np.asarray(bs)
    return {
        "instances": len(kps),
        "usable": len(e),
        "bev_median_m": float(np.median(e)),
        "bev_mean_m": float(e.mean()),
        "coverage": float(np.mean(e <= np.log(2) * b)),
        "median_error_over_b": float(np.median(e / b)),
    }


def synth(sequences: int = 1500, seed: int = 0, pose_std_deg: float = 0.0) -> dict:
    """The ankle path and its uncertainty on the simulator (its detector noise model, cameras
    1.5-10 m high, people 2-40 m away; the box from the noisy keypoints' extent, so ankles only)."""
    from mtvideo.synth.generate import SynthSettings, simulate

    rng = np.random.default_rng(seed)
    a, keep = simulate(rng, sequences, SynthSettings(), None)
    errs, bs, dists = [], [], []
    old = fusion.BOX_WEIGHT
    fusion.BOX_WEIGHT = 0.0
    try:
        for i in np.flatnonzero(keep):
            for t in np.flatnonzero(a["valid"][i]):
                k = a["keypoints"][i, t].astype(np.float64)[None]
                seen = k[0, :, 2] > 0
                if seen.sum() < 2:
                    continue
                u, v = k[0, seen, 0], k[0, seen, 1]
                cam = Camera(K=a["K"][i].astype(np.float64),
                             R_world_from_cam=a["R_world_from_cam"][i, t].astype(np.float64),
                             center_world=a["cam_center"][i, t].astype(np.float64),
                             image_size=tuple(int(x) for x in a["image_size"][i]))  # fmt: skip
                box = np.array([[u.min(), v.min(), u.max(), v.max()]])
                xy, b, ok = fusion.ground_position(cam, k, box, pose_std_deg)
                if ok[0]:
                    truth = a["pos_world"][i, t, :2]
                    errs.append(float(np.linalg.norm(xy[0] - truth)))
                    bs.append(float(b[0]))
                    dists.append(float(np.linalg.norm(truth - cam.center_world[:2])))
    finally:
        fusion.BOX_WEIGHT = old
    e, b, d = np.asarray(errs), np.asarray(bs), np.asarray(dists)
    out = {"frames": len(e), "bev_median_m": float(np.median(e)),
           "coverage": float(np.mean(e <= np.log(2) * b)), "bins": {}}  # fmt: skip
    for lo, hi in ((0, 10), (10, 20), (20, 30), (30, 99)):
        sel = (d >= lo) & (d < hi)
        if sel.any():
            out["bins"][f"{lo}-{hi} m"] = {
                "frames": int(sel.sum()),
                "bev_median_m": float(np.median(e[sel])),
                "coverage": float(np.mean(e[sel] <= np.log(2) * b[sel])),
            }
    return out


# -- where the feet are not seen: the network, a one-factor height prior, or both (issue 25) -----

#: the crops of ``--feetless``: the keypoints a cut through the legs removes (COCO indices)
CROPS: dict[str, tuple[int, ...]] = {
    "as detected": (),
    "ankles cut": (15, 16),
    "knees and ankles cut": (13, 14, 15, 16),
}


def _folds_by_image(names: list[str], folds: int, seed: int) -> np.ndarray:
    """Fold index (0..folds-1) per instance, whole images (and their mirrored copies) together."""
    images = sorted(set(names))
    order = np.random.default_rng(seed).permutation(len(images))
    fold_of = {images[i]: k % folds for k, i in enumerate(order)}
    return np.array([fold_of[n] for n in names])


def _fit_blend(net: np.ndarray, raw: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """The prior's factor (least mean |Δr|), then the network's weight in the blend (a grid of
    0.05, least mean |Δr|) and the blend's mean relative |error| (its Laplace b per metre)."""
    from mtvideo.model.evaluate import best_scale

    ok = np.isfinite(raw) & np.isfinite(net)
    s = best_scale(raw[ok], truth[ok])
    grid = np.linspace(0.0, 1.0, 21)
    cost = [np.abs(w * net[ok] + (1 - w) * s * raw[ok] - truth[ok]).mean() for w in grid]
    w = float(grid[int(np.argmin(cost))])
    rel = np.abs(w * net[ok] + (1 - w) * s * raw[ok] - truth[ok]) / truth[ok]
    return s, w, float(rel.mean())


def _kitti_cases(path: Path) -> tuple[dict, np.ndarray, list[str]]:
    """Per crop: the shipped localizer's distance through the pipeline's keypoint rule, and the
    raw height prior (factor 1) on the same kept keypoints; the true distances; image names."""
    import json as _json

    from mtvideo.model import load_model
    from mtvideo.model.batches import prepare
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.evaluate import apply_keypoint_rule, localize_prepared
    from mtvideo.pipeline.localize import height_prior_distance
    from mtvideo.pose.base import model_keypoint_threshold

    data = from_kitti_json(path)
    names = _json.loads(path.read_text())["train"]["names"]
    mt = load_model(None, backend="openpifpaf")
    r_true = np.linalg.norm(
        np.asarray(data.pos_world)[:, 0] - np.asarray(data.cam_center)[:, 0], axis=1
    )
    fy = np.asarray(data.K)[:, 1, 1]
    cases = {}
    for case, cut in CROPS.items():
        kps = np.array(data.keypoints, np.float32, copy=True)
        kps[:, :, list(cut)] = 0.0
        kept = apply_keypoint_rule(
            replace(data, keypoints=kps), model_keypoint_threshold("openpifpaf")
        )
        _, r_net = localize_prepared(mt, prepare(kept))
        kk = np.asarray(kept.keypoints)[:, 0].astype(np.float64)
        raw = np.array(
            [height_prior_distance(kk[i : i + 1], fy[i], 1.0)[0] for i in range(len(kk))]
        )
        cases[case] = (r_net[:, 0].numpy().astype(np.float64), raw)
    return cases, r_true, names


def feetless(path: Path, folds: int = 5, seed: int = 0) -> dict:
    """Mean |Δr| (m) on KITTI ``train.json``, out of fold (images grouped): the shipped localizer
    (through the pipeline's keypoint rule, as ``process`` feeds it), the height prior of
    :func:`~mtvideo.pipeline.localize.height_prior_distance` on the same keypoints (its factor
    fitted on the other folds) and their blend (weight fitted there too), for each crop of
    :data:`CROPS`. The prior's factor, weight and b are fitted on the two cut crops pooled (the
    case the feet do not place); ``fit_all`` gives them fitted on every fold. The localizer
    trained on these images (stages LK, LK2): its rows are in-sample, i.e. optimistic."""
    cases, r_true, names = _kitti_cases(path)
    fold = _folds_by_image(names, folds, seed)
    cut = [c for c, idx in CROPS.items() if idx]
    out: dict = {"instances": len(r_true), "folds": folds}
    pooled = [np.concatenate([cases[c][i] for c in cut]) for i in (0, 1)]
    truth2, fold2 = np.tile(r_true, len(cut)), np.tile(fold, len(cut))
    fits = [_fit_blend(pooled[0][fold2 != k], pooled[1][fold2 != k], truth2[fold2 != k])
            for k in range(folds)]  # fmt: skip
    s_all, w_all, b_all = _fit_blend(pooled[0], pooled[1], truth2)
    out["fit_all"] = {"prior_factor": round(s_all, 3), "feetless_net_weight": w_all,
                      "feetless_b_rel": round(b_all, 3)}  # fmt: skip
    out["fits_by_fold"] = [[round(s, 3), w] for s, w, _ in fits]
    for case, (net, raw) in cases.items():
        prior, blend = np.full_like(raw, np.nan), np.full_like(raw, np.nan)
        for k, (s, w, _) in enumerate(fits):
            held = fold == k
            prior[held] = s * raw[held]
            blend[held] = w * net[held] + (1 - w) * prior[held]
        ok = np.isfinite(prior)
        row: dict = {"scored": int(ok.sum()), "prior_undefined": int((~ok).sum())}
        for name, est in (("network", net), ("height prior", prior), ("blend", blend)):
            err = np.abs(est[ok] - r_true[ok])
            rel = 100 * (err / r_true[ok]).mean()
            row[name] = {"mean_abs_m": round(float(err.mean()), 3),
                         "median_abs_m": round(float(np.median(err)), 3),
                         "mean_rel_pct": round(float(rel), 2)}  # fmt: skip
        out[case] = row
    return out


# -- the box padding and the box weight, away from the example clip (issue 25) ------------------


def kitti_feet(path: Path, max_depth_m: float = 40.0) -> dict:
    """On KITTI ``train.json``: where the real ground and head top lie relative to OpenPifpaf's
    keypoint box (the 3D box's bottom and top projected at the person's depth), in the padding
    rule's units (the keypoint box's larger side ``L``), against ``PAD_BOTTOM``/``PAD_TOP``; then
    the feet's BEV error with the box bottom weighted 0…1 against the ankles, the tracker's box
    padded by the shipped and by the measured bottom padding (the camera level, at its height
    above each person's ground)."""
    import json as _json

    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.geometry import intrinsics_from_normalized
    from mtvideo.tracking.poses import DEFAULT_PADDING, BoxPadding, boxes_from_keypoints

    d = _json.loads(path.read_text())["train"]
    X, Y = np.asarray(d["X"], float), np.asarray(d["Y"], float)
    kps = np.asarray(d["kps"], float).reshape(len(X), 3, 17).transpose(0, 2, 1)
    bottom, top = [], []
    for i in range(len(X)):
        K = intrinsics_from_normalized(X[i], kps[i, :, :2])
        z, r, psi, h = Y[i, 2], Y[i, 3], Y[i, 1], Y[i, 4]
        seen = kps[i, :, 2] > 0
        if z > max_depth_m or seen.sum() < 2 or kps[i, 15:17, 2].max() < fusion.MIN_ANKLE_CONF:
            continue
        y_ground = r * np.cos(psi)
        v_ground = K[1, 2] + K[1, 1] * y_ground / z
        v_top = K[1, 2] + K[1, 1] * (y_ground - h) / z
        u, v = kps[i, seen, 0], kps[i, seen, 1]
        side = max(u.max() - u.min(), v.max() - v.min())
        bottom.append((v_ground - v.max()) / side)
        top.append((v.min() - v_top) / side)
    out: dict = {"instances_with_ankles": len(bottom)}
    for name, vals, shipped in (("bottom", bottom, DEFAULT_PADDING.bottom),
                                ("top", top, DEFAULT_PADDING.top)):  # fmt: skip
        q = np.percentile(vals, [25, 50, 75])
        out[f"pad_{name}"] = {"median": round(float(q[1]), 3), "iqr": [round(float(q[0]), 3),
                              round(float(q[2]), 3)], "shipped": shipped}  # fmt: skip
    data = from_kitti_json(path)
    k = np.array(data.keypoints[:, 0], np.float64)
    truth = np.asarray(data.pos_world)[:, 0, :2]
    measured = BoxPadding(top=DEFAULT_PADDING.top, bottom=out["pad_bottom"]["median"],
                          side=DEFAULT_PADDING.side)  # fmt: skip
    for label, padding in (("shipped padding", DEFAULT_PADDING), ("measured padding", measured)):
        boxes = boxes_from_keypoints(k, padding=padding)
        rows = {}
        for w in (0.0, 0.25, 0.5, 0.75, 1.0):
            errs = []
            for i in range(len(k)):
                # the camera's height above this person's own ground (the label's box bottom),
                # not the rig's nominal 1.65 m: a sloping road would otherwise bias every cue
                centre = np.r_[data.cam_center[i, 0][:2], Y[i, 3] * np.cos(Y[i, 1])]
                cam = Camera(K=np.asarray(data.K[i], np.float64),
                             R_world_from_cam=data.R_world_from_cam[i, 0],
                             center_world=centre)  # fmt: skip
                feet = fusion.FeetModel(box_weight=w)
                xy, _, ok = fusion.ground_position(cam, k[i : i + 1], boxes[i : i + 1], 0.0, feet)
                if ok[0] and np.linalg.norm(truth[i] - cam.center_world[:2]) <= max_depth_m:
                    errs.append(float(np.linalg.norm(xy[0] - truth[i])))
            rows[f"box_weight {w}"] = {"usable": len(errs),
                                       "bev_median_m": round(float(np.median(errs)), 3),
                                       "bev_mean_m": round(float(np.mean(errs)), 3)}  # fmt: skip
        out[label] = rows
    return out


def _crop_poses(poses: Path, out: Path, keep: float) -> None:
    """``poses`` with every person's box cut to its top ``keep`` share and the keypoints below
    the cut dropped (a crop by the frame or an obstacle), written to ``out`` with its meta."""
    from mtvideo.pose.jsonio import PoseJsonlWriter, read_poses
    from mtvideo.pose.types import Person

    meta = Path(f"{poses}.meta.json")
    if meta.is_file():
        Path(f"{out}.meta.json").write_text(meta.read_text())
    if keep >= 1.0:  # no crop: the poses as they are
        out.write_bytes(poses.read_bytes())
        return
    with PoseJsonlWriter(out) as sink:
        for frame in read_poses(poses):
            people = []
            for p in frame.people:
                box = np.array(p.bbox, np.float64)
                cut = box[1] + keep * (box[3] - box[1])
                k = np.array(p.keypoints, np.float64)
                k[k[:, 1] > cut] = 0.0
                people.append(Person(keypoints=k, bbox=np.r_[box[:3], cut], score=p.score))
            sink.write(frame.index, frame.time_s, people)


def clip_feetless(args: argparse.Namespace) -> dict:
    """The example clip (a check only) with every person's box cut to its top ``--keep`` share:
    ``process`` with the camera file (or self-calibrated), the blend of ``pipeline/localize.py``
    against the network alone (``feetless_net_weight`` 1), scored with ``evaluate-trajectories``'
    code (in the self-calibrated frame through the true camera with ``--self-calibrated``)."""
    import tempfile

    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.settings import (
        CameraSettings,
        ModelSettings,
        OutputSettings,
        PoseSettings,
        ProcessSettings,
    )

    gt = read_gt3d(args.gt)
    camera = Camera.from_file(args.camera)
    out: dict = {"keep": args.keep}
    with tempfile.TemporaryDirectory() as tmp:
        cut = Path(tmp) / "cut.poses.jsonl"
        _crop_poses(args.poses, cut, args.keep)
        for label, w in (("blend", fusion.FEETLESS_NET_WEIGHT), ("network alone", 1.0)):
            settings = ProcessSettings(
                pose=PoseSettings(poses_file=cut),
                camera=CameraSettings(file=None if args.self_calibrated else args.camera),
                model=ModelSettings(feet=fusion.FeetModel(feetless_net_weight=w)),
                output=OutputSettings(dir=Path(tmp) / label, video=False, formats=("csv",)),
            )
            process_video(args.video, settings)
            rows = read_tracks_csv(Path(tmp) / label / f"{args.video.stem}.tracks.csv")
            res = evaluate_trajectories(rows, gt, camera_truth=camera, tracking=False)
            out[label] = {key: res[key] for key in ("bev_error_m", "distance_error", "prediction")}
    return out


def yolo_localizer(synth_dir: Path) -> dict:
    """The shipped file's two localizers (LK2's, the default; LK's, used for YOLO keypoints) on
    simulated data (``mtvideo synth``; every split), through YOLO's keypoint rule (0.5, at which
    the simulator's missing rates are YOLO's): which one to use for YOLO, away from the clip."""
    from mtvideo.model import load_model
    from mtvideo.model.data import TrajectoryData, read_dataset
    from mtvideo.model.evaluate import evaluate
    from mtvideo.pose.base import model_keypoint_threshold

    data = TrajectoryData.concat([read_dataset(synth_dir, s) for s in ("train", "val", "test")])
    out: dict = {"sequences": len(data.keypoints)}
    for label, backend in (("LK2 (default)", "openpifpaf"), ("LK (used for YOLO)", "yolo")):
        res = evaluate(load_model(None, backend=backend), data,
                       kp_threshold=model_keypoint_threshold("yolo"))  # fmt: skip
        o = res.overall
        out[label] = {"loc_ade_m": round(o.loc_ade, 3), "dist_err_m": round(o.dist_err, 3),
                      "dist_rel_err_pct": round(o.dist_rel_err, 2),
                      "coverage": round(o.dist_coverage, 3)}  # fmt: skip
    return out


def _issue25_modes() -> dict | None:
    """The measurements of issue 25 (``--yolo-localizer``, ``--kitti-feet``, ``--feetless``,
    ``--clip-feetless``), or None when the command line asks for another one."""
    one = {"--yolo-localizer": yolo_localizer, "--kitti-feet": kitti_feet, "--feetless": feetless}
    if len(sys.argv) == 3 and sys.argv[1] in one:
        return one[sys.argv[1]](Path(sys.argv[2]))
    if len(sys.argv) > 1 and sys.argv[1] == "--clip-feetless":
        cp = argparse.ArgumentParser(prog="ground.py --clip-feetless")
        cp.add_argument("video", type=Path)
        cp.add_argument("poses", type=Path)
        cp.add_argument("gt", type=Path)
        cp.add_argument("--camera", type=Path, required=True)
        cp.add_argument("--keep", type=float, default=0.7, help="share of each box kept (1: all)")
        cp.add_argument(
            "--self-calibrated", action="store_true", help="process without the camera file"
        )
        return clip_feetless(cp.parse_args(sys.argv[2:]))
    return None


def main() -> None:
    if len(sys.argv) == 2 and sys.argv[1] == "--synth":
        print(json.dumps(synth(), indent=2))
        return
    if len(sys.argv) in (3, 4) and sys.argv[1] == "--kitti":
        pose_std = float(sys.argv[3]) if len(sys.argv) == 4 else 0.0
        print(json.dumps(kitti(Path(sys.argv[2]), pose_std), indent=2))
        return
    measured = _issue25_modes()
    if measured is not None:
        print(json.dumps(measured, indent=2))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tracks", type=Path)
    ap.add_argument("gt", type=Path)
    ap.add_argument("--camera", type=Path, required=True)
    ap.add_argument("--net", type=Path, help="the same run with --no-ground-fusion")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = read_tracks_csv(args.tracks)
    gt = read_gt3d(args.gt)
    camera = Camera.from_file(args.camera)
    pose = (rows.summary or {}).get("pose") or {}
    threshold = float(pose.get("model_keypoint_threshold", 0.15))
    net_xy, net_b = rows.bev, rows["loc_sigma_m"]
    if args.net is not None:
        net = read_tracks_csv(args.net)
        same = len(net) == len(rows) and all(
            np.array_equal(net[c], rows[c]) for c in ("frame", "track_id", "x1", "y2")
        )
        if not same:
            sys.exit(f"{args.net}: not the same rows as {args.tracks}")
        net_xy, net_b = net.bev, net["loc_sigma_m"]
        variants_net = {"net": net}
    else:
        variants_net = {}
    variants = {"tool": rows, **variants_net}
    usable_share = {}
    for name, wb in (("ankles", 0.0), ("box", 1.0), ("feet", fusion.BOX_WEIGHT)):
        xy, b, ok = feet(rows, camera, threshold, wb)
        usable_share[name] = float(ok.mean())
        variants[name] = with_positions(rows, np.where(ok[:, None], xy, net_xy),
                                        np.where(ok, b, net_b))  # fmt: skip
        if name == "feet":
            fxy, fb = fusion.fuse_ground(xy, b, ok, net_xy, net_b)
            variants["fused"] = with_positions(rows, fxy, fb)
    from mtvideo.model import load_model

    mt = load_model(None)
    own_mt = {"mt_own": lambda obs: mt.predict(obs.astype(np.float32))}
    out = {}
    for name, v in variants.items():
        res = evaluate_trajectories(v, gt, camera_truth=camera, tracking=False, predictors=own_mt)
        out[name] = {
            "bev_error_m": res["bev_error_m"],
            "distance_error": res["distance_error"],
            "coverage": {k: res["coverage"][k] for k in ("bev", "distance", "median_error_over_b")},
            "prediction": res["prediction"],
            "usable_share": usable_share.get(name, usable_share.get("feet")),
        }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{'variant':8} {'BEV med':>8} {'mean':>6} {'p90':>6} {'|Δd| med':>8} {'rel %':>6} "
          f"{'cover':>6} {'usable':>6} {'CV ADE/FDE':>12} {'KF ADE/FDE':>12} "
          f"{'MT ADE/FDE':>12}")  # fmt: skip
    for name, r in out.items():
        e, d, c, p = r["bev_error_m"], r["distance_error"], r["coverage"], r["prediction"]
        share = "" if name == "tool" else f"{r['usable_share']:.2f}"
        print(f"{name:8} {e['median']:8.3f} {e['mean']:6.3f} {e['p90']:6.3f} "
              f"{d['median_abs_m']:8.3f} {d['median_rel_pct']:6.2f} {c['bev']:6.3f} {share:>6} "
              f"{p['cv']['ade_m']:5.2f}/{p['cv']['fde_m']:5.2f}  "
              f"{p['kalman']['ade_m']:5.2f}/{p['kalman']['fde_m']:5.2f}  "
              f"{p['mt_own']['ade_m']:5.2f}/{p['mt_own']['fde_m']:5.2f}")  # fmt: skip
    rows = out["tool"]["prediction"]
    print(
        f"the tool's own prediction column on these {rows['rows']} rows: "
        f"{rows['tool']['ade_m']:.2f}/{rows['tool']['fde_m']:.2f}; MT ADE/FDE: the shipped "
        "predictor on each variant's own 2 Hz positions"
    )


if __name__ == "__main__":
    main()
