"""The results table of the shipped model, every row computed here from checkpoints and data.

    python benchmarks/results.py --data runs/train/synth --runs runs/train
    python benchmarks/results.py --render     # only rewrite the documents from docs/results.json

1. Held-out synthetic test split: localization ADE and prediction ADE/FDE (m) for the rows of the
   paper's tables 1-4 (MonoLoco-style single frame, MT without L_dir, MT; training orders L→T,
   L→LT, L→T→LT; constant-velocity and Kalman predictors fed by each localizer), overall and by
   distance bin; and the camera-aware ground fusion on and off. The ablation models come from
   ``scripts/train_default.sh``'s runs; where ``--runs`` lacks their checkpoints, their rows are
   carried over from docs/results.json with the run they were measured in (they do not depend on
   the shipped file). The shipped model's rows are always computed here.
2. ETH/UCY eth and hotel (scenes the shipped predictor never saw), obs 4 / pred 6 at 2 Hz, from
   true positions and with 0.3 m of noise on the observed steps: the shipped predictor vs
   constant velocity vs Kalman (``mtvideo evaluate-predictor``'s protocol and seed).
3. Distance error on the real OpenPifpaf keypoints of KITTI (``train.json``) through the
   pipeline's keypoint rule (confidence >= 0.15) and from every keypoint: the shipped localizer vs
   the pinhole height prior r = f·1.7 m / keypoint height with its best single factor fitted on
   the same file (``mtvideo evaluate``'s rows).

Writes ``docs/results.md`` and ``docs/results.json`` and replaces the table between the results
markers of ``docs/model_card.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch

from mtvideo.pose.rule import MIN_KEPT

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
START, END = "<!-- results:start -->", "<!-- results:end -->"


def _load(path: Path):
    from mtvideo.model import load_model

    return load_model(path)


def _combine(localizer_model, predictor_module):
    from mtvideo.model import MonoTransmotion

    return MonoTransmotion(localizer_model.localizer, predictor_module).eval()


def _rule_predictor(kind: str):
    from mtvideo.model.checkpoint import make_module

    return make_module("predictor", kind, None)


#: the ablation checkpoints of scripts/train_default.sh that table 1 compares with the shipped file
ABLATIONS = ("L_monoloco.pt", "L_nodir.pt", "T.pt", "LT_from_L.pt")
SHIPPED_ROW = "MT (shipped)"
SHIPPED_ORDER_ROW = "shipped"


def synthetic_rows(
    data_dir: Path, runs: Path, shipped: Path, recorded: dict
) -> tuple[list[dict], dict]:
    from mtvideo.model.batches import prepare
    from mtvideo.model.data import read_dataset
    from mtvideo.model.evaluate import evaluate

    test = read_dataset(data_dir, "test")
    prepared: dict[bool, object] = {}

    def ev(model) -> dict:
        zm = model.localizer.config.zero_missing
        if zm not in prepared:
            prepared[zm] = prepare(test, zm)
        return evaluate(model, prepared[zm]).to_dict()

    mt = _load(shipped)
    shipped_rows = [{"table": "localizers", "row": SHIPPED_ROW, **ev(mt)}]
    for kind, pname in (("kalman", "Kalman"), ("cv", "constant velocity")):
        shipped_rows.append({"table": "rule predictors", "row": f"MT + {pname}",
                             **ev(_combine(mt, _rule_predictor(kind)))})  # fmt: skip
    shipped_rows.append({**shipped_rows[0], "table": "training order", "row": SHIPPED_ORDER_ROW})
    if all((runs / name).is_file() for name in ABLATIONS):
        t_model = _load(runs / "T.pt")
        ablations: list[dict] = []
        locs = {
            "MonoLoco (single frame)": runs / "L_monoloco.pt",
            "MT w/o L_dir": runs / "L_nodir.pt",
        }
        for name, path in locs.items():
            loc = _load(path)
            ablations.append({"table": "localizers", "row": f"{name} + MT predictor",
                              **ev(_combine(loc, t_model.predictor))})  # fmt: skip
            for kind, pname in (("kalman", "Kalman"), ("cv", "constant velocity")):
                ablations.append({"table": "rule predictors", "row": f"{name} + {pname}",
                                  **ev(_combine(loc, _rule_predictor(kind)))})  # fmt: skip
        for label, ckpt in (("L→T", runs / "T.pt"), ("L→LT", runs / "LT_from_L.pt")):
            ablations.append({"table": "training order", "row": label, **ev(_load(ckpt))})
        for row in ablations:
            row["measured"] = "this run"
    else:  # the ablations do not depend on the shipped file: keep their recorded rows
        shipped_labels = {r["row"] for r in shipped_rows} | {"MT (shipped, L→T→LT)"}
        ablations = []
        for r in recorded.get("synthetic", []):
            if r["row"] in shipped_labels:
                continue
            row = dict(r)
            if row["row"] == "L→T→LT (shipped)":  # shipped until its predictor was replaced
                row["row"] = "L→T→LT"
            row.setdefault("measured", recorded.get("meta", "an earlier run"))
            ablations.append(row)
    order = ("localizers", "rule predictors", "training order")
    rows = sorted(ablations + shipped_rows, key=lambda r: order.index(r["table"]))
    fusion = ground_fusion_rows(mt, test)
    return rows, fusion


def ground_fusion_rows(mt, data) -> dict:
    """Localization ADE of the shipped localizer with and without the ground-plane fusion, on the
    test sequences whose every step is detected (the fusion needs the camera pose); and the
    prediction ADE/FDE of the MT, Kalman and constant-velocity predictors from either input.

    The localizer is causal, so its first 4 steps here are what it gives on the 4 observed steps
    alone: the predictors see exactly the input ``mtvideo process`` gives them."""
    from ray_fusion import fuse_distance, ground_distance_arrays

    from mtvideo.model.evaluate import BINS
    from mtvideo.model.predictor import SIGMA_PER_B

    full = np.asarray(data.valid).all(axis=1)
    kps = np.asarray(data.keypoints)[full]
    K = np.asarray(data.K)[full]
    R = np.asarray(data.R_world_from_cam)[full]
    C = np.asarray(data.cam_center)[full]
    truth = np.asarray(data.pos_world)[full]
    n, T = kps.shape[:2]
    errs = {"off": [], "on": []}
    predictors = {
        "MT predictor": mt.predictor.eval(),
        "Kalman": _rule_predictor("kalman").eval(),
        "constant velocity": _rule_predictor("cv").eval(),
    }
    pred_errs = {key: {name: [] for name in predictors} for key in errs}
    obs = mt.obs_len
    dists = []
    for start in range(0, n, 1024):
        sl = slice(start, start + 1024)
        loc = mt.localize(kps[sl], K[sl])
        xyz = loc.xyz_cam.astype(np.float64)
        r = loc.distance_m.astype(np.float64)
        b = loc.sigma_m.astype(np.float64)
        m = len(xyz)
        K_steps = np.repeat(K[sl][:, None], T, axis=1).reshape(m * T, 3, 3)
        rg, sg = ground_distance_arrays(
            K_steps,
            R[sl].reshape(-1, 3, 3),
            C[sl].reshape(-1, 3),
            kps[sl].reshape(-1, 17, 3),
            loc.box_size_m[..., 0].reshape(-1),
        )
        rf, bf = fuse_distance(r.reshape(-1), b.reshape(-1), rg, sg)
        scale = (rf / np.maximum(r.reshape(-1), 1e-6)).reshape(m, T, 1)
        fused = (("off", xyz, b), ("on", xyz * scale, bf.reshape(m, T)))
        for key, cam, scale_b in fused:
            world = np.einsum("ntij,ntj->nti", R[sl], cam) + C[sl]
            errs[key].append(np.linalg.norm(world[..., :2] - truth[sl][..., :2], axis=-1))
            seen = torch.as_tensor(world[:, :obs, :2], dtype=torch.float32)
            sigma = torch.as_tensor(SIGMA_PER_B * scale_b[:, :obs], dtype=torch.float32)
            future = truth[sl][:, obs : obs + mt.pred_len, :2]
            for name, predictor in predictors.items():
                with torch.no_grad():  # as the pipeline does: each step's noise from its b
                    out = mt.predict_relative(seen, predictor, sigma).numpy()
                pred_errs[key][name].append(np.linalg.norm(out - future, axis=-1))
        dists.append(np.linalg.norm(truth[sl] - C[sl], axis=-1))
    d = np.concatenate(dists).reshape(-1)
    out = {"sequences": int(n)}
    for key in ("off", "on"):
        e = np.concatenate(errs[key]).reshape(-1)
        out[key] = {"overall": float(e.mean())}
        for lo, hi, name in BINS:
            sel = (d >= lo) & (d < hi)
            out[key][name] = float(e[sel].mean()) if sel.any() else math.nan
        out[key]["prediction"] = {}
        for name, parts in pred_errs[key].items():
            pe = np.concatenate(parts)
            out[key]["prediction"][name] = [float(pe.mean()), float(pe[:, -1].mean())]
    return out


#: the scenes the shipped predictor never saw, and the noise of the second column (m per axis)
ETH_SCENES = ("biwi_eth", "biwi_hotel")
ETH_NOISE_M = 0.3


def eth_ucy_rows(shipped: Path) -> list[dict]:
    """``mtvideo evaluate-predictor`` on eth and hotel, from true and from noisy positions."""
    from mtvideo.evaluation.predictor import evaluate_predictors, trajectory_windows

    mt = _load(shipped)
    rows = []
    for scene in ETH_SCENES:
        windows = trajectory_windows(SHARED / "eth_ucy" / f"{scene}.txt")
        row: dict = {"scene": scene, "windows": len(windows)}
        for key, noise in (("exact", 0.0), ("noisy", ETH_NOISE_M)):
            res = evaluate_predictors(windows, ("mt", "cv", "kalman"), noise, 0, mt)
            row[key] = {n: [v["ade_m"], v["fde_m"]] for n, v in res["predictors"].items()}
        rows.append(row)
    return rows


#: the fold runs of stages LK and LK2 (scripts/train_default.sh): each left one fold of KITTI's
#: images out of both passes
KITTI_FOLDS = 5


def kitti_out_of_fold(runs: Path, data, threshold: float) -> dict | None:
    """Mean |Δr| and coverage of the LK2 fold models, each on the images it never saw (through
    the pipeline rule), or None when ``runs`` lacks them."""
    from mtvideo.model.data import group_folds
    from mtvideo.model.evaluate import evaluate

    paths = [runs / f"LK2.f{i}.pt" for i in range(1, KITTI_FOLDS + 1)]
    if not all(p.is_file() for p in paths):
        return None
    folds = group_folds(data.scene, KITTI_FOLDS)
    err = cover = frames = 0.0
    for i, path in enumerate(paths):
        m = evaluate(_load(path), data[folds == i], kp_threshold=threshold).to_dict()["overall"]
        err += m["dist_err"] * m["loc_frames"]
        cover += m["dist_coverage"] * m["loc_frames"]
        frames += m["loc_frames"]
    return {"overall": err / frames, "coverage": cover / frames, "frames": int(frames)}


def kitti_rows(shipped: Path, runs: Path) -> dict:
    """``mtvideo evaluate --data train.json`` through the pipeline rule and from every keypoint,
    and the out-of-fold error of the same recipe (the shipped localizer saw these frames)."""
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.evaluate import evaluate
    from mtvideo.pose.base import model_keypoint_threshold

    data = from_kitti_json(SHARED / "kitti_pifpaf" / "train.json")
    mt = _load(shipped)
    threshold = model_keypoint_threshold("openpifpaf")
    out: dict = {"instances": len(data), "kp_threshold": threshold}
    out["out_of_fold"] = kitti_out_of_fold(runs, data, threshold)
    for key, rule in (("pipeline rule", threshold), ("every keypoint", None)):
        res = evaluate(mt, data, kp_threshold=rule).to_dict()
        prior = res["baselines"]["height prior"]
        out[key] = {
            "shipped localizer": {
                "overall": res["overall"]["dist_err"],
                "rel_pct": res["overall"]["dist_rel_err"],
                "coverage": res["overall"]["dist_coverage"],
                **{b: m["dist_err"] for b, m in res["bins"].items()},
            },
            "height prior": {
                "overall": prior["dist_err"],
                "rel_pct": prior["dist_rel_err"],
                "factor": prior["factor"],
                "unscaled": prior["dist_err_unscaled"],
            },
        }
    return out


def _fmt(v, digits: int = 3) -> str:
    bad = v is None or (isinstance(v, float) and not math.isfinite(v))
    return "–" if bad else f"{v:.{digits}f}"


def _bin_table(first: list[str], rows: list[tuple[list[str], dict]], bins) -> list[str]:
    """A markdown table: the ``first`` columns, then one column per distance bin."""
    lines = ["| " + " | ".join([*first, *bins]) + " |", "|" + "---|" * (len(first) + len(bins))]
    for cells, values in rows:
        lines.append("| " + " | ".join([*cells, *(_fmt(values[b]) for b in bins)]) + " |")
    return lines


def markdown(rows, fusion, eth, kitti, meta) -> str:
    bins = ("0-10 m", "10-20 m", "20-30 m", ">30 m")
    lines = [
        f"Produced by `python benchmarks/results.py` ({meta}).",
        "",
        "**1. Held-out synthetic test split** (scenes biwi_eth and biwi_hotel, never trained on).",
        "Localization ADE in BEV over every detected step; prediction ADE/FDE over the 6 future",
        "steps, absolute (anchored at the estimated last observed position). Metres. Heading:",
        "mean angle (degrees) between the estimated and the true BEV step of a walking person.",
        "",
        "| table | model | loc ADE | heading | pred ADE | pred FDE | "
        + " | ".join(f"loc {b}" for b in bins)
        + " |",
        "|---|---|---|---|---|---|" + "---|" * len(bins),
    ]
    carried = sorted({r["measured"] for r in rows if r.get("measured", "this run") != "this run"})
    for r in rows:
        o = r["overall"]
        lines.append(
            f"| {r['table']} | {r['row']} | {_fmt(o['loc_ade'])} | {_fmt(o['heading_err'], 1)} | "
            f"{_fmt(o['pred_ade'])} | "
            f"{_fmt(o['pred_fde'])} | "
            + " | ".join(_fmt(r["bins"].get(b, {}).get("loc_ade")) for b in bins)
            + " |"
        )
    if carried:
        lines += [
            "",
            "The ablation rows (all but the shipped model's) were measured in an earlier run "
            f"({'; '.join(carried)}) of the same code on the same data: they do not depend on the "
            "shipped file, and their checkpoints come from `scripts/train_default.sh`.",
        ]
    lines += [
        "",
        f"Camera-aware ground fusion (shipped localizer, {fusion['sequences']} fully detected "
        "test sequences), localization ADE:",
        "",
    ]
    labels = (("off", "learned distance only"), ("on", "fused with the feet on the ground"))
    lines += _bin_table(["fusion", "overall"],
                        [([label, _fmt(fusion[k]["overall"])], fusion[k]) for k, label in labels],
                        bins)  # fmt: skip
    names = ("MT predictor", "Kalman", "constant velocity")
    if all("prediction" in fusion[k] for k, _ in labels):
        lines += [
            "",
            "Prediction from the same sequences, 4 observed steps localized with or without the "
            "fusion, ADE/FDE (m):",
            "",
            "| fusion | " + " | ".join(names) + " |",
            "|---" * (len(names) + 1) + "|",
        ]
        for k, label in labels:
            cells = ["/".join(_fmt(v) for v in fusion[k]["prediction"][n]) for n in names]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    names = (("mt", "shipped MT predictor"), ("cv", "constant velocity"), ("kalman", "Kalman"))
    lines += [
        "",
        "**2. ETH/UCY eth and hotel** (scenes the shipped predictor never saw), every window of 4 "
        "observed + 6 future steps at 2 Hz, ADE/FDE (m), `mtvideo evaluate-predictor`: from true "
        f"positions, and with Gaussian noise of {ETH_NOISE_M} m per axis on the observed steps "
        "(seed 0; the MT predictor is told the level, as the pipeline tells it each position's "
        "uncertainty).",
        "",
        "| scene | windows | input | " + " | ".join(label for _, label in names) + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    for e in eth:
        for key, label in (("exact", "true positions"), ("noisy", f"{ETH_NOISE_M} m noise")):
            cells = ["/".join(_fmt(v) for v in e[key][n]) for n, _ in names]
            lines.append(f"| {e['scene']} | {e['windows']} | {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"**3. Real OpenPifpaf keypoints on KITTI** ({kitti['instances']} instances of "
        "`train.json`, `mtvideo evaluate`): mean |r̂ − r| (m), relative error, and for the "
        "localizer the share of errors within ln 2·b (0.5 when b is honest). Pipeline rule: the "
        f"keypoints under confidence {kitti['kp_threshold']} are dropped, as `mtvideo process` "
        f"drops them, unless fewer than {MIN_KEPT} reach it (then the {MIN_KEPT} most confident "
        "stay). Height prior: r = f·1.7 m / keypoint height, times its best single factor "
        "fitted on this file. The shipped localizer's last stages trained on these frames "
        "(stages LK and LK2), so its rows are in-sample; the out-of-fold row scores the same "
        "recipe run five times, each time on the images it left out.",
        "",
        "| keypoints | method | mean | rel. % | coverage / factor | " + " | ".join(bins) + " |",
        "|---|---|---|---|---|" + "---|" * len(bins),
    ]
    oof = kitti.get("out_of_fold")
    if oof:
        dashes = " | ".join("–" * len(bins))
        label = f"the same recipe, out of fold ({KITTI_FOLDS} folds by image)"
        lines.append(f"| pipeline rule | {label} | {_fmt(oof['overall'])} | – | "
                     f"{_fmt(oof['coverage'], 2)} | {dashes} |")  # fmt: skip
    for key in ("pipeline rule", "every keypoint"):
        loc, prior = kitti[key]["shipped localizer"], kitti[key]["height prior"]
        lines.append(f"| {key} | shipped localizer | {_fmt(loc['overall'])} | "
                     f"{_fmt(loc['rel_pct'], 1)} | {_fmt(loc['coverage'], 2)} | "
                     + " | ".join(_fmt(loc[b]) for b in bins) + " |")  # fmt: skip
        dashes = " | ".join("–" * len(bins))
        lines.append(f"| {key} | height prior × {_fmt(prior['factor'], 3)} | "
                     f"{_fmt(prior['overall'])} | {_fmt(prior['rel_pct'], 1)} | "
                     f"{_fmt(prior['factor'], 3)} | {dashes} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _write(path: Path, text: str) -> None:
    from mtvideo.io_utils import atomic_open

    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def _replace_block(path: Path, block: str) -> None:
    if not path.is_file():
        return
    text = path.read_text(encoding="utf-8")
    if START in text and END in text:
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
        _write(path, f"{head}{START}\n{block}{END}{tail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, help="synthetic dataset folder")
    parser.add_argument("--runs", type=Path, help="folder of the trained runs")
    parser.add_argument("--render", action="store_true",
                        help="only rewrite the documents from docs/results.json")  # fmt: skip
    parser.add_argument("--shipped", type=Path,
                        default=REPO / "mtvideo" / "weights" / "monotransmotion.pt")  # fmt: skip
    parser.add_argument("--no-write", action="store_true", help="only print")
    args = parser.parse_args()
    if args.render:
        render(json.loads((REPO / "docs" / "results.json").read_text(encoding="utf-8")))
        return
    if args.data is None or args.runs is None:
        parser.error("--data and --runs are required (or --render)")
    t0 = time.perf_counter()
    torch.set_num_threads(1)  # one thread: OpenMP threads stall on a busy machine
    results_json = REPO / "docs" / "results.json"
    recorded = (
        json.loads(results_json.read_text(encoding="utf-8")) if results_json.is_file() else {}
    )
    eth = eth_ucy_rows(args.shipped)
    kitti = kitti_rows(args.shipped, args.runs)
    rows, fusion = synthetic_rows(args.data, args.runs, args.shipped, recorded)
    meta = f"data {args.data.name}, {time.perf_counter() - t0:.0f} s"
    synth_meta = json.loads((args.data / "meta.json").read_text(encoding="utf-8"))
    record = {
        "data": {k: synth_meta[k] for k in ("n", "seed", "generator_version", "counts")},
        "synthetic": rows,
        "ground_fusion": fusion,
        "eth_ucy": eth,
        "kitti": kitti,
        "meta": meta,
    }
    if args.no_write:
        print(_markdown_of(record))
        return
    (REPO / "docs").mkdir(exist_ok=True)
    _write(REPO / "docs" / "results.json", json.dumps(record, indent=2))
    render(record)


def _markdown_of(record: dict) -> str:
    return markdown(record["synthetic"], record["ground_fusion"], record["eth_ucy"],
                    record["kitti"], record["meta"])  # fmt: skip


def render(record: dict) -> None:
    """Print the tables and write them to docs/results.md and the model card."""
    md = _markdown_of(record)
    print(md)
    _write(REPO / "docs" / "results.md", "# Results\n\n" + md)
    for doc in (REPO / "docs" / "model_card.md",):
        _replace_block(doc, md)


if __name__ == "__main__":
    main()
