"""Commands of the model stage: ``mtvideo train {localizer,predictor,joint}`` and
``mtvideo evaluate``. Thin wrappers over :func:`mtvideo.model.train.train` and
:func:`mtvideo.model.evaluate.evaluate`; option defaults come from
:data:`mtvideo.model.settings.STAGE_DEFAULTS`."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from mtvideo.cli.console import console, err_console, progress_bar
from mtvideo.cli.train_options import train_options
from mtvideo.errors import InputError, ResourceError
from mtvideo.model.settings import TrainSettings

train_app = typer.Typer(
    help="Train MonoTransmotion: localizer (L), then predictor (T), then joint (LT).",
    no_args_is_help=True,
)


class LocalizerKind(StrEnum):
    transformer = "transformer"
    monoloco = "monoloco"


class PredictorKind(StrEnum):
    model = "model"
    cv = "cv"
    kalman = "kalman"


class KeypointBackend(StrEnum):
    openpifpaf = "openpifpaf"
    yolo = "yolo"


def _setup(device: str, threads: int) -> None:
    import torch

    if threads > 0:
        torch.set_num_threads(threads)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ResourceError(
            f"device {device!r} requested but CUDA is not available; use --device cpu"
        )


def _check_out(out: Path, overwrite: bool) -> None:
    if not out.parent.is_dir():
        raise InputError("the output folder does not exist", out.parent)
    if out.exists() and not overwrite:
        raise InputError("already exists; pass --overwrite to replace it", out)


def _provenance(data: Path) -> dict:
    from mtvideo.model.data import read_meta

    meta = read_meta(data) if data.is_dir() else {}
    return {"path": str(data), "meta": meta, "command": " ".join(sys.argv)}


def _run_training(
    stage: str,
    data: Path,
    out: Path,
    init: Path | None,
    overwrite: bool,
    device: str,
    threads: int,
    settings,
    localizer_kind: str | None = None,
    extra: ExtraData | None = None,
) -> None:
    from mtvideo.model.checkpoint import build_model, load_checkpoint
    from mtvideo.model.convert import load_data
    from mtvideo.model.train import train

    _setup(device, threads)
    _check_out(out, overwrite)
    if init is not None:
        model, info = load_checkpoint(init, device)
        history = list(info.get("history", []))
        if localizer_kind and localizer_kind != model.localizer_kind:
            raise InputError(f"--init holds a {model.localizer_kind} localizer", init)
    elif stage != "localizer":
        raise InputError(f"the {stage} stage starts from a trained model; pass --init CKPT")
    else:
        model, history = build_model(localizer=localizer_kind or "transformer").to(device), []
    train_data = load_data(data, "train")
    val_data = load_data(data, "val")
    provenance = _provenance(data)
    if extra is not None and extra.path is not None:
        train_data, provenance["extra"] = extra.merge(train_data)
        err_console.print(
            f"training on {provenance['extra']['sequences']} sequences of {extra.path} "
            f"beside {provenance['extra']['base_sequences']} of {data}"
        )
    metric = "val loc ADE" if stage == "localizer" else "val pred ADE"
    with progress_bar("{task.fields[status]}") as progress:
        task = progress.add_task(f"{stage} epoch 1/{settings.epochs}", total=None, status="")

        def on_batch(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        best = [math.inf]

        def on_epoch(ep) -> None:
            best[0] = min(best[0], ep.metric)
            mark = " *" if ep.improved else ""
            progress.console.print(
                f"epoch {ep.epoch + 1:>4}  loss {ep.train_loss:8.4f}  {metric} {ep.metric:7.3f} m"
                f"{mark}  ({ep.seconds:.1f} s)"
            )
            nxt = min(ep.epoch + 2, settings.epochs)
            progress.update(
                task,
                description=f"{stage} epoch {nxt}/{settings.epochs}",
                completed=0,
                status=f"best {best[0]:.3f} m",
            )

        result = train(
            model,
            stage,
            train_data,
            val_data,
            settings,
            checkpoint=out,
            history=history,
            provenance=provenance,
            on_batch=on_batch,
            on_epoch=on_epoch,
        )
    err_console.print(
        f"best {metric} {result.best_metric:.3f} m at epoch {result.best_epoch + 1}; "
        f"{result.sequences_per_s:.0f} sequences/s; saved {out}"
    )


@dataclass(frozen=True)
class ExtraData:
    """Real single frames (e.g. KITTI ``train.json``) mixed into the localizer's training set:
    padded to the data's steps, optionally with mirrored copies, repeated ``repeat`` times, with
    one fold (grouped by ``scene``, i.e. KITTI's image names; mirrored copies stay in their
    instance's fold) held out for cross-validation."""

    path: Path | None = None
    repeat: int = 1
    mirror: bool = True
    hold_out: str | None = None

    def merge(self, base):
        from mtvideo.model.convert import load_data
        from mtvideo.model.data import TrajectoryData, group_folds, mirror, pad_steps, parse_fold

        data = load_data(self.path, "train")
        if data.seq_len > base.seq_len:
            raise InputError(
                f"{data.seq_len}-step sequences, longer than the {base.seq_len} of --data",
                self.path,
            )
        info = {"path": str(self.path), "instances": len(data), "repeat": self.repeat}
        if self.hold_out is not None:
            i, k = parse_fold(self.hold_out)
            folds = group_folds(data.scene, k)
            data = data[folds != i]
            info.update(held_out_fold=f"{i + 1}/{k}", instances=len(data))
        parts = [data, mirror(data)] if self.mirror else [data]
        one = pad_steps(TrajectoryData.concat(parts), base.seq_len)
        info.update(mirrored=self.mirror, sequences=len(one) * self.repeat)
        info["base_sequences"] = len(base)
        merged = TrajectoryData.concat([base, *[one] * self.repeat], source=base.source)
        return merged, info


ExtraOpt = Annotated[
    Path | None,
    typer.Option(
        "--extra-data",
        help="Real single frames (KITTI train.json) to mix into the training split.",
    ),
]
RepeatOpt = Annotated[
    int, typer.Option("--extra-repeat", min=1, help="Copies of --extra-data per epoch.")
]
MirrorOpt = Annotated[
    bool, typer.Option("--extra-mirror/--no-extra-mirror", help="Add mirrored copies.")
]
HoldOpt = Annotated[
    str | None,
    typer.Option(
        "--hold-out-fold",
        help="I/K: leave fold I of K of --extra-data out (grouped by image), for "
        "cross-validation with `mtvideo evaluate --fold I/K`.",
    ),
]

DataOpt = Annotated[Path, typer.Option("--data", help="Dataset folder (train/ and val/ splits).")]
OutOpt = Annotated[Path, typer.Option("--out", help="Checkpoint to write (.pt).")]
InitOpt = Annotated[Path | None, typer.Option("--init", help="Start from this checkpoint.")]
OverOpt = Annotated[bool, typer.Option("--overwrite", help="Replace an existing --out.")]
DevOpt = Annotated[str, typer.Option("--device", help="torch device.")]
ThrOpt = Annotated[int, typer.Option("--threads", help="torch CPU threads (0: torch's default).")]


@train_app.command("localizer")
@train_options("localizer")
def train_localizer(
    data: DataOpt,
    out: OutOpt,
    init: InitOpt = None,
    localizer: Annotated[
        LocalizerKind, typer.Option(help="Architecture.")
    ] = LocalizerKind.transformer,
    settings: TrainSettings | None = None,  # the stage's options (train_options)
    extra_data: ExtraOpt = None,
    extra_repeat: RepeatOpt = 1,
    extra_mirror: MirrorOpt = True,
    hold_out_fold: HoldOpt = None,
    overwrite: OverOpt = False,
    device: DevOpt = "cpu",
    threads: ThrOpt = 0,
) -> None:
    """Stage L: train the localizer (Laplace + L1 + lambda_dir * L_dir)."""
    if hold_out_fold is not None and extra_data is None:
        raise InputError("--hold-out-fold needs --extra-data")
    extra = ExtraData(extra_data, extra_repeat, extra_mirror, hold_out_fold)
    _run_training(
        "localizer", data, out, init, overwrite, device, threads, settings, localizer.value, extra
    )


@train_app.command("predictor")
@train_options("predictor")
def train_predictor(
    data: DataOpt,
    out: OutOpt,
    init: Annotated[Path, typer.Option("--init", help="Checkpoint with the trained localizer.")],
    settings: TrainSettings | None = None,  # the stage's options (train_options)
    overwrite: OverOpt = False,
    device: DevOpt = "cpu",
    threads: ThrOpt = 0,
) -> None:
    """Stage T: train the predictor on the frozen localizer's estimated trajectories."""
    _run_training("predictor", data, out, init, overwrite, device, threads, settings)


@train_app.command("joint")
@train_options("joint")
def train_joint(
    data: DataOpt,
    out: OutOpt,
    init: Annotated[Path, typer.Option("--init", help="Checkpoint after stages L and T.")],
    settings: TrainSettings | None = None,  # the stage's options (train_options)
    overwrite: OverOpt = False,
    device: DevOpt = "cpu",
    threads: ThrOpt = 0,
) -> None:
    """Stage LT: fine-tune both end to end (gradients reach the localizer)."""
    if settings.w_loc <= 0:
        raise InputError(
            f"--w-loc must be > 0 (got {settings.w_loc}): the localizer must stay supervised"
        )
    _run_training("joint", data, out, init, overwrite, device, threads, settings)


def _fmt(v: float, n: int) -> str:
    return "-" if n == 0 or not math.isfinite(v) else f"{v:.3f}"


def results_table(result, title: str) -> Table:
    table = Table(title=title, caption="metres; heading: mean step-direction error, degrees")
    for col in (
        "distance",
        "frames",
        "loc ADE",
        "|Δr|",
        "heading",
        "seqs",
        "pred ADE",
        "pred FDE",
    ):
        table.add_column(col, justify="right")
    rows = [("all", result.overall), *result.bins.items()]
    for name, m in rows:
        table.add_row(
            name,
            str(m.loc_frames),
            _fmt(m.loc_ade, m.loc_frames),
            _fmt(m.dist_err, m.loc_frames),
            _fmt(m.heading_err, m.heading_steps),
            str(m.pred_sequences),
            _fmt(m.pred_ade, m.pred_sequences),
            _fmt(m.pred_fde, m.pred_sequences),
        )
    return table


def distance_table(result) -> Table:
    """Distance camera → person: the localizer by bin, then the height prior rows."""
    from mtvideo.model.evaluate import PRIOR_HEIGHT_M

    table = Table(
        title="distance r (camera → person)",
        caption="cover: share of frames with |Δr| ≤ ln2·b, b the Laplace scale (0.5 = honest); "
        f"height prior: r = f·{PRIOR_HEIGHT_M} m / keypoint height, × its best single factor "
        "fitted on these frames",
    )
    for col in ("estimate", "distance", "frames", "|Δr| m", "|Δr|/r %", "cover", "factor"):
        table.add_column(col, justify="right")
    for name, m in [("all", result.overall), *result.bins.items()]:
        n = m.loc_frames
        table.add_row(
            "localizer",
            name,
            str(n),
            _fmt(m.dist_err, n),
            _fmt(m.dist_rel_err, n),
            _fmt(m.dist_coverage, n),
            "",
        )
    for name, p in result.baselines.items():
        n = p.get("frames", 0)
        if n:
            table.add_row(
                name,
                "all",
                str(n),
                _fmt(p["dist_err"], n),
                _fmt(p["dist_rel_err"], n),
                "",
                f"{p['factor']:.3f}",
            )
    return table


def evaluate_command(
    data: Annotated[
        Path,
        typer.Option(
            "--data", help="Dataset folder, KITTI train.json or released MonoTransmotion JSON."
        ),
    ],
    model: Annotated[
        Path | None, typer.Option("--model", help="Checkpoint (default: shipped).")
    ] = None,
    split: Annotated[str, typer.Option(help="Split of a dataset folder.")] = "test",
    predictor: Annotated[
        PredictorKind, typer.Option(help="Predictor: the checkpoint's, or a rule-based baseline.")
    ] = PredictorKind.model,
    official_localizer: Annotated[
        Path | None, typer.Option(help="Released best_loc_model.pth (instead of --model).")
    ] = None,
    official_predictor: Annotated[
        Path | None, typer.Option(help="Released best_traj_model.pth (with --official-localizer).")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Also write the metrics here.")
    ] = None,
    backend: Annotated[
        KeypointBackend,
        typer.Option(
            help="Pose backend that made the keypoints: its keypoint rule is applied (as "
            "`mtvideo process` applies it) and its own localizer used when the checkpoint has "
            "one."
        ),
    ] = KeypointBackend.openpifpaf,
    all_keypoints: Annotated[
        bool,
        typer.Option(
            "--all-keypoints", help="Feed every keypoint with confidence > 0 (the old behaviour)."
        ),
    ] = False,
    fold: Annotated[
        str | None,
        typer.Option(
            "--fold",
            help="I/K: score only fold I of K (grouped by scene, i.e. KITTI's image names), the "
            "fold a model trained with `--hold-out-fold I/K` never saw.",
        ),
    ] = None,
    batch_size: Annotated[int, typer.Option(min=1)] = 512,
    device: DevOpt = "cpu",
    threads: ThrOpt = 0,
) -> None:
    """Localization ADE, distance error (absolute, relative, uncertainty coverage), the height
    prior, and prediction ADE/FDE, overall and by distance (0-10-20-30 m)."""
    from mtvideo.model.evaluate import evaluate
    from mtvideo.pose.base import model_keypoint_threshold

    _setup(device, threads)
    if json_out is not None and not json_out.parent.is_dir():
        raise InputError("the output folder does not exist", json_out.parent)
    mt, untrained = _model_to_evaluate(
        model, official_localizer, official_predictor, predictor, backend.value, device
    )
    dataset = _evaluation_data(data, split, fold)
    threshold = None if all_keypoints else model_keypoint_threshold(backend.value)
    result = evaluate(mt, dataset, batch_size=batch_size, kp_threshold=threshold)
    rule = "every keypoint" if threshold is None else f"keypoints ≥ {threshold:g} confidence"
    if fold is not None:
        rule += f"; fold {fold}"
    title = f"{data} ({dataset.seq_len}-step sequences, {len(dataset)}; {rule})"
    console.print(results_table(result, title))
    console.print(distance_table(result))
    if untrained and result.overall.pred_sequences:
        err_console.print(
            f"warning: {untrained}; its prediction numbers are meaningless "
            "(train stage T, or pass --predictor kalman)"
        )
    if json_out is not None:
        run = {"data": str(data), "model": str(model), "split": split}
        rule_name = "all" if threshold is None else backend.value
        run.update(predictor=predictor.value, keypoint_rule=rule_name, fold=fold)
        _write_json(json_out, {**run, **result.to_dict()})


def _write_json(path: Path, record: dict) -> None:
    from mtvideo.io_utils import atomic_open

    with atomic_open(path) as fh:
        json.dump(record, fh, indent=2)
        fh.write("\n")


def _model_to_evaluate(
    model: Path | None,
    official_localizer: Path | None,
    official_predictor: Path | None,
    predictor: PredictorKind,
    backend: str,
    device: str,
):
    """The model ``evaluate`` scores, and why its predictions mean nothing ("" if they do)."""
    from mtvideo.model.checkpoint import build_model, import_official, load_checkpoint, load_model
    from mtvideo.model.mt import MonoTransmotion

    untrained = ""
    if official_localizer is not None:
        if official_predictor is None:
            raise InputError("--official-localizer needs --official-predictor too")
        mt = import_official(official_localizer, official_predictor).to(device)
    elif model is not None:
        mt, info = load_checkpoint(model, device, backend=backend)
        stages = {h.get("stage") for h in info.get("history", [])}
        if (
            predictor is PredictorKind.model
            and mt.predictor_kind == "transformer"
            and not (stages & {"predictor", "joint"})
        ):
            untrained = f"{model} has no trained predictor (stages: {', '.join(sorted(stages))})"
    else:
        mt = load_model(None, device, backend=backend)
    if predictor is not PredictorKind.model:
        rule = build_model(predictor=predictor.value).predictor
        mt = MonoTransmotion(mt.localizer, rule).eval()
    return mt, untrained


def _evaluation_data(data: Path, split: str, fold: str | None):
    """The dataset ``evaluate`` scores: ``split`` of ``data``, only fold I of K with ``fold``."""
    from mtvideo.model.convert import load_data

    dataset = load_data(data, split)
    if fold is not None:
        from mtvideo.model.data import group_folds, parse_fold

        i, k = parse_fold(fold)
        dataset = dataset[group_folds(dataset.scene, k) == i]
    return dataset


def register(app: typer.Typer) -> None:
    """Add this stage's commands to ``app``."""
    app.add_typer(train_app, name="train")
    app.command("evaluate")(evaluate_command)
