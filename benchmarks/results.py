"""The results table of the shipped model, every row computed here from checkpoints and data.

    python benchmarks/results.py --data runs/train/synth --runs runs/train [--eth-steps 1500]
    python benchmarks/results.py --render     # only rewrite the documents from docs/results.json

1. Held-out synthetic test split: localization ADE and prediction ADE/FDE (m) for the rows of the
   paper's tables 1-4 (MonoLoco-style single frame, MT without L_dir, MT; training orders L→T,
   L→LT, L→T→LT; constant-velocity and Kalman predictors fed by each localizer), overall and by
   distance bin; and the camera-aware ground fusion on and off.
2. ETH/UCY from true positions, leave one scene out (obs 4 / pred 6 at 2 Hz): a predictor
   trained on the other scenes vs constant velocity vs Kalman; and the shipped predictor on the
   scenes it never saw.
3. Distance error on the real OpenPifpaf keypoints of KITTI (``train.json``, never used for
   training): the shipped localizer vs the pinhole height prior r = f·1.7 m / keypoint height.

Writes ``docs/results.md`` and ``docs/results.json`` and replaces the table between the results
markers of ``README.md`` and ``docs/model_card.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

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


def synthetic_rows(data_dir: Path, runs: Path, shipped: Path) -> tuple[list[dict], dict]:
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
    t_model = _load(runs / "T.pt")
    rows: list[dict] = []
    locs = {
        "MonoLoco (single frame)": _load(runs / "L_monoloco.pt"),
        "MT w/o L_dir": _load(runs / "L_nodir.pt"),
        "MT": mt,
    }
    for name, loc in locs.items():
        predictor = mt.predictor if name == "MT" else t_model.predictor
        label = "MT (shipped, L→T→LT)" if name == "MT" else f"{name} + MT predictor"
        rows.append({"table": "localizers", "row": label, **ev(_combine(loc, predictor))})
        for kind, pname in (("kalman", "Kalman"), ("cv", "constant velocity")):
            rows.append({"table": "rule predictors", "row": f"{name} + {pname}",
                         **ev(_combine(loc, _rule_predictor(kind)))})  # fmt: skip
    for label, ckpt in (("L→T", runs / "T.pt"), ("L→LT", runs / "LT_from_L.pt"),
                        ("L→T→LT (shipped)", shipped)):  # fmt: skip
        rows.append({"table": "training order", "row": label, **ev(_load(ckpt))})
    fusion = ground_fusion_rows(mt, test)
    return rows, fusion


def ground_fusion_rows(mt, data) -> dict:
    """Localization ADE of the shipped localizer with and without the ground-plane fusion, on the
    test sequences whose every step is detected (the fusion needs the camera pose); and the
    prediction ADE/FDE of the MT, Kalman and constant-velocity predictors from either input.

    The localizer is causal, so its first 4 steps here are what it gives on the 4 observed steps
    alone: the predictors see exactly the input ``mtvideo process`` gives them."""
    from mtvideo.model.evaluate import BINS
    from mtvideo.pipeline.fusion import fuse_distance, ground_distance_arrays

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
        rf, _ = fuse_distance(r.reshape(-1), b.reshape(-1), rg, sg)
        scale = (rf / np.maximum(r.reshape(-1), 1e-6)).reshape(m, T, 1)
        for key, cam in (("off", xyz), ("on", xyz * scale)):
            world = np.einsum("ntij,ntj->nti", R[sl], cam) + C[sl]
            errs[key].append(np.linalg.norm(world[..., :2] - truth[sl][..., :2], axis=-1))
            seen = torch.as_tensor(world[:, :obs, :2], dtype=torch.float32)
            anchor = seen[:, -1:]
            future = truth[sl][:, obs : obs + mt.pred_len, :2]
            for name, predictor in predictors.items():
                with torch.no_grad():
                    out = (predictor(seen - anchor) + anchor).numpy()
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


def _train_predictor(train: np.ndarray, steps: int, seed: int = 0):
    """A fresh MT predictor trained on true-position windows (N, 10, 2), relative to step 4.

    The released architecture with the residual output (corrections to constant velocity), a
    fixed number of steps and no model selection: the held-out scene is only ever tested on.
    """
    from mtvideo.model.checkpoint import make_module
    from mtvideo.model.losses import trajectory_loss

    torch.manual_seed(seed)
    pred = make_module("predictor", "transformer", {"residual": "cv"})
    opt = torch.optim.Adam(pred.parameters(), lr=1e-4)
    x = torch.as_tensor(train, dtype=torch.float32)
    g = torch.Generator().manual_seed(seed)
    pred.train()
    for _ in range(steps):
        idx = torch.randint(0, len(x), (64,), generator=g)
        w = x[idx]
        # random rotations: the scenes' frames have no meaning
        a = torch.rand(len(w), generator=g) * 2 * math.pi
        rot = torch.stack([torch.cos(a), -torch.sin(a), torch.sin(a), torch.cos(a)], 1)
        w = w @ rot.view(-1, 2, 2).transpose(1, 2)
        anchor = w[:, 3:4]
        out = pred(w[:, :4] - anchor)
        loss = trajectory_loss(out, w[:, 4:] - anchor)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(pred.parameters(), 1.0)
        opt.step()
    return pred.eval()


@torch.no_grad()
def _ade_fde(predictor, windows: np.ndarray) -> tuple[float, float]:
    x = torch.as_tensor(windows, dtype=torch.float32)
    anchor = x[:, 3:4]
    out = predictor(x[:, :4] - anchor) + anchor
    err = torch.linalg.vector_norm(out - x[:, 4:], dim=-1)
    return float(err.mean()), float(err[:, -1].mean())


def _fold_row(fold, shipped: Path, steps: int) -> dict:
    """One leave-one-scene-out fold (runs in a worker process, one torch thread)."""
    torch.set_num_threads(1)
    held, train, test = fold
    row = {"scene": held, "windows": len(test)}
    if steps > 0:  # a fresh predictor per fold: about 0.4 s a step on one CPU core
        row["MT predictor (LOSO)"] = _ade_fde(_train_predictor(train, steps), test)
    row["constant velocity"] = _ade_fde(_rule_predictor("cv").eval(), test)
    row["Kalman"] = _ade_fde(_rule_predictor("kalman").eval(), test)
    if held in ("eth", "hotel"):  # never seen by the shipped model (test split)
        row["shipped MT predictor"] = _ade_fde(_load(shipped).predictor.eval(), test)
    return row


def eth_ucy_rows(shipped: Path, steps: int, pool) -> list:
    """Futures of the four folds' rows, computed in ``pool`` while the caller does other work."""
    from mtvideo.synth.trajectories import loso_folds

    return [pool.submit(_fold_row, fold, shipped, steps) for fold in loso_folds(SHARED / "eth_ucy")]


def kitti_rows(shipped: Path) -> dict:
    from mtvideo.model.convert import from_kitti_json
    from mtvideo.model.evaluate import BINS

    data = from_kitti_json(SHARED / "kitti_pifpaf" / "train.json")
    mt = _load(shipped)
    kps = np.asarray(data.keypoints)  # (N, 1, 17, 3)
    K = np.asarray(data.K)
    loc = mt.localize(kps, K)
    r_hat = loc.distance_m[:, 0]
    truth = np.asarray(data.pos_world)[:, 0]
    C = np.asarray(data.cam_center)[:, 0]
    r = np.linalg.norm(truth - C, axis=-1)
    k = kps[:, 0]
    vis = k[:, :, 2] > 0
    ys = np.where(vis, k[:, :, 1], np.nan)
    h_px = np.nanmax(ys, axis=1) - np.nanmin(ys, axis=1)
    r_prior = K[:, 1, 1] * 1.7 / np.maximum(h_px, 1.0)
    out = {"instances": len(r)}
    for name, est in (("shipped localizer", r_hat), ("height prior", r_prior)):
        e = np.abs(est - r)
        res = {"overall": float(np.mean(e)), "median": float(np.median(e))}
        for lo, hi, label in BINS:
            sel = (r >= lo) & (r < hi)
            res[label] = float(e[sel].mean()) if sel.any() else math.nan
        out[name] = res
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


def markdown(rows, fusion, eth, kitti, meta, eth_steps: int) -> str:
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
    for r in rows:
        o = r["overall"]
        lines.append(
            f"| {r['table']} | {r['row']} | {_fmt(o['loc_ade'])} | {_fmt(o['heading_err'], 1)} | "
            f"{_fmt(o['pred_ade'])} | "
            f"{_fmt(o['pred_fde'])} | "
            + " | ".join(_fmt(r["bins"].get(b, {}).get("loc_ade")) for b in bins)
            + " |"
        )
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
    lines += [
        "",
        "**2. ETH/UCY from true positions**, leave one scene out, obs 4 / pred 6 at 2 Hz, "
        "ADE/FDE (m). MT predictor (LOSO): the released architecture with the residual output",
        "(corrections to constant velocity), trained from scratch on the true positions of the "
        f"other scenes for {eth_steps} steps of 64 windows, without model selection. The shipped",
        "predictor never saw eth and hotel (the test split); univ was in its training split and "
        "zara1 in its validation split, so it is scored on eth and hotel only. Why no learned "
        "predictor beats constant velocity here: `python benchmarks/eth_transfer.py`.",
        "",
        "| held-out scene | windows | MT predictor (LOSO) | constant velocity | Kalman "
        "| shipped MT predictor |",
        "|---|---|---|---|---|---|",
    ]
    keys = ("MT predictor (LOSO)", "constant velocity", "Kalman", "shipped MT predictor")
    for e in eth:
        cells = ["/".join(_fmt(v) for v in e[key]) if key in e else "–" for key in keys]
        lines.append(f"| {e['scene']} | {e['windows']} | " + " | ".join(cells) + " |")
    cells = []  # the classic ETH/UCY summary: the unweighted mean over the held-out scenes
    for key in keys:
        vals = [e[key] for e in eth if key in e]
        full = len(vals) == len(eth) and len(eth) > 1
        means = [_fmt(float(np.mean(v))) for v in zip(*vals, strict=True)] if full else []
        cells.append("/".join(means) or "–")
    windows = sum(e["windows"] for e in eth)
    lines.append(f"| mean of the scenes | {windows} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"**3. Real OpenPifpaf keypoints on KITTI** ({kitti['instances']} instances of "
        "`train.json`, never trained on): mean |r̂ − r| (m).",
        "",
    ]
    lines += _bin_table(["method", "mean", "median"],
                        [([key, _fmt(kitti[key]["overall"]), _fmt(kitti[key]["median"])],
                          kitti[key]) for key in ("shipped localizer", "height prior")],
                        bins)  # fmt: skip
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
    parser.add_argument("--eth-steps", type=int, default=1500,
                        help="steps of a fresh MT predictor per fold (0: skip)")  # fmt: skip
    parser.add_argument("--workers", type=int, default=2, help="processes for the LOSO folds")
    parser.add_argument("--no-write", action="store_true", help="only print")
    args = parser.parse_args()
    if args.render:
        render(json.loads((REPO / "docs" / "results.json").read_text(encoding="utf-8")))
        return
    if args.data is None or args.runs is None:
        parser.error("--data and --runs are required (or --render)")
    t0 = time.perf_counter()
    torch.set_num_threads(1)  # one thread per process: OpenMP threads stall on a busy machine
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=ctx) as pool:
        futures = eth_ucy_rows(args.shipped, args.eth_steps, pool)
        rows, fusion = synthetic_rows(args.data, args.runs, args.shipped)
        kitti = kitti_rows(args.shipped)
        eth = [f.result() for f in futures]
    meta = f"data {args.data.name}, {time.perf_counter() - t0:.0f} s"
    synth_meta = json.loads((args.data / "meta.json").read_text(encoding="utf-8"))
    record = {
        "data": {k: synth_meta[k] for k in ("n", "seed", "generator_version", "counts")},
        "synthetic": rows,
        "ground_fusion": fusion,
        "eth_ucy": eth,
        "kitti": kitti,
        "meta": meta,
        "eth_steps": args.eth_steps,
    }
    if args.no_write:
        print(_markdown_of(record))
        return
    (REPO / "docs").mkdir(exist_ok=True)
    _write(REPO / "docs" / "results.json", json.dumps(record, indent=2))
    render(record)


def _markdown_of(record: dict) -> str:
    return markdown(record["synthetic"], record["ground_fusion"], record["eth_ucy"],
                    record["kitti"], record["meta"], record["eth_steps"])  # fmt: skip


def render(record: dict) -> None:
    """Print the tables and write them to docs/results.md, README.md and the model card."""
    md = _markdown_of(record)
    print(md)
    _write(REPO / "docs" / "results.md", "# Results\n\n" + md)
    for doc in (REPO / "README.md", REPO / "docs" / "model_card.md"):
        _replace_block(doc, md)


if __name__ == "__main__":
    main()
