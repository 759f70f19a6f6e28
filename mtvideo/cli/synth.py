"""Commands of the synth stage: ``mtvideo synth``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from mtvideo.synth.generate import SynthSettings

_DEFAULT_ETH_UCY = Path("..") / "shared" / "data" / "eth_ucy"
_D = SynthSettings()  # the single source of defaults


def synth(
    out: Annotated[Path, typer.Option("--out", help="Dataset folder to create.")],
    n: Annotated[int, typer.Option("--n", min=1, help="Number of sequences (all splits).")],
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
    workers: Annotated[
        int, typer.Option("--workers", min=0, help="Processes; 0 = CPU count, at most 4.")
    ] = 0,
    eth_ucy: Annotated[
        Path, typer.Option("--eth-ucy", help="Folder of the ETH/UCY *.txt trajectory files.")
    ] = _DEFAULT_ETH_UCY,
    real_fraction: Annotated[
        float,
        typer.Option(min=0.0, max=1.0, help="Share of real ETH/UCY motion (rest synthetic)."),
    ] = _D.real_fraction,
    val_scenes: Annotated[
        str, typer.Option(help="Comma-separated ETH/UCY scenes for validation.")
    ] = ",".join(_D.val_scenes),
    test_scenes: Annotated[
        str, typer.Option(help="Comma-separated ETH/UCY scenes for test.")
    ] = ",".join(_D.test_scenes),
    min_valid_steps: Annotated[
        int, typer.Option(min=1, help="Minimum detected steps per sequence.")
    ] = _D.min_valid_steps,
    shard_size: Annotated[
        int, typer.Option(min=1, help="Sequences per .npz shard.")
    ] = _D.shard_size,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an existing dataset in --out.")
    ] = False,
) -> None:
    """Simulate monocular training sequences (keypoints, cameras, true positions) into --out."""

    from mtvideo.cli.console import console, progress_bar
    from mtvideo.synth.generate import generate_dataset

    def scenes(text: str) -> tuple[str, ...]:
        return tuple(s.strip() for s in text.split(",") if s.strip())

    settings = SynthSettings(
        real_fraction=real_fraction,
        val_scenes=scenes(val_scenes),
        test_scenes=scenes(test_scenes),
        min_valid_steps=min_valid_steps,
        shard_size=shard_size,
    )
    if workers == 0:
        workers = max(1, min(4, os.cpu_count() or 1))
    with progress_bar() as bar:
        task = bar.add_task("synth", total=n)
        meta = generate_dataset(
            out,
            n,
            seed=seed,
            settings=settings,
            eth_ucy=eth_ucy if real_fraction > 0 else None,
            workers=workers,
            overwrite=overwrite,
            progress=lambda done: bar.update(task, completed=done),
        )
    counts = ", ".join(f"{k} {v}" for k, v in meta["counts"].items())
    console.print(f"wrote {out} ({counts})")


def register(app: typer.Typer) -> None:
    """Add this stage's commands to ``app``."""
    app.command("synth")(synth)
