"""``mtvideo info`` and ``mtvideo doctor``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.table import Table

from mtvideo.cli.console import console, err_console, print_error
from mtvideo.errors import MtvideoError


def info(
    videos: Annotated[list[Path], typer.Argument(help="Video files to describe.")],
    fps: Annotated[
        float | None, typer.Option(help="Frame rate to assume instead of the stored one.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON lines instead.")] = False,
) -> None:
    """Describe video files: container, codec, size, frame rate, frame count, duration."""
    import json

    from mtvideo.video import probe_video

    failed = 0
    for path in videos:
        try:
            meta = probe_video(path)
        except MtvideoError as exc:
            failed += 1
            print_error(exc)
            continue
        if as_json:
            record = meta.as_dict()
            if fps is not None:
                record["fps_override"] = fps
            typer.echo(json.dumps(record))
            continue
        table = Table(title=str(path), title_justify="left", show_header=False, box=None)
        table.add_column(style="bold")
        table.add_column()
        measured = "?" if meta.fps_measured is None else f"{meta.fps_measured:.3f}"
        rows = [
            ("container", meta.container),
            ("codec", f"{meta.codec} ({meta.pixel_format})"),
            ("size", f"{meta.width}×{meta.height}"),
            ("fps stored", f"{meta.fps_stored:.3f}"),
            ("fps measured", f"{measured} (from timestamps)"),
            ("frames", str(meta.frame_count)),
            ("duration", f"{meta.duration_s:.3f} s"),
            ("rotation", f"{meta.rotation}°"),
            ("file size", f"{meta.size_bytes / 1e6:.2f} MB"),
        ]
        if fps is not None:
            rows.append(("fps override", f"{fps:g} → duration {meta.frame_count / fps:.3f} s"))
        for key, value in rows:
            table.add_row(key, value)
        console.print(table)
    if failed:
        raise typer.Exit(2)


def doctor() -> None:
    """Check that everything the main job needs is installed, and say what to do if not."""
    from mtvideo.doctor import run_checks

    checks = run_checks()
    table = Table(title="mtvideo doctor", title_justify="left", box=box.SIMPLE_HEAD)
    table.add_column("check")
    table.add_column("status")
    table.add_column("details", overflow="fold")
    for check in checks:
        status = {"ok": "[green]ok[/]", "warn": "[yellow]warn[/]", "fail": "[red]missing[/]"}[
            check.status
        ]
        table.add_row(check.name, status, check.detail)
    console.print(table)
    missing = [c for c in checks if c.status == "fail" and c.required]
    for check in missing:
        err_console.print(f"[bold red]missing:[/] {check.name}: {check.fix}")
    if missing:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add ``info`` and ``doctor`` to ``app``."""
    app.command()(info)
    app.command()(doctor)
