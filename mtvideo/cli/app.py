"""Assembles the Typer application from the per-stage command modules."""

from __future__ import annotations

import gc
import logging
import sys
from typing import Annotated

import typer
from typer.core import TyperGroup

from mtvideo import __version__
from mtvideo.cli.console import INTERRUPTED_EXIT, err_console, print_error
from mtvideo.errors import MtvideoError


class _Group(TyperGroup):
    """Turns an :class:`MtvideoError` from any command into ``error: ...`` and its exit code, and
    Ctrl-C into one ``interrupted`` line and exit 130 (Click would print ``Aborted!`` or nothing).
    """

    def invoke(self, ctx: typer.Context):
        try:
            return super().invoke(ctx)
        except MtvideoError as exc:
            print_error(exc)
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            err_console.print("interrupted")
            raise typer.Exit(INTERRUPTED_EXIT) from None


app = typer.Typer(
    name="mtvideo",
    cls=_Group,
    help="Metric pedestrian trajectories from monocular video (MonoTransmotion).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mtvideo {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
    verbose: Annotated[int, typer.Option("--verbose", "-v", count=True, help="More logging.")] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Only warnings and errors.")] = False,
) -> None:
    """Metric pedestrian trajectories from monocular video (MonoTransmotion)."""
    level = logging.WARNING if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")


def _register_all() -> None:
    from mtvideo.cli import info, model, pose, process, synth, tracking

    for module in (process, info, pose, tracking, model, synth):
        module.register(app)
    __import__("mtvideo.cli.calibrate", fromlist=["register"]).register(app)
    __import__("mtvideo.cli.evaluate", fromlist=["register"]).register(app)


_register_all()


def main() -> None:
    """Console-script entry point (``mtvideo``).

    The process ends without a last garbage collection of its heap: after a run, torch, the
    networks and the libraries hold millions of objects, and the interpreter's final collections
    over them were two thirds of its shutdown (with torch, Ultralytics, pandas, matplotlib,
    OpenCV and SciPy imported: 2.5-3.2 s, and 0.7-1.1 s after ``gc.freeze()``, on the loaded
    2-core development machine). The objects are left to the operating system; every output is
    closed and committed before, and exit handlers still run.
    """
    from mtvideo.interrupts import install

    install()
    try:
        app()
    except KeyboardInterrupt:
        err_console.print("interrupted")
        sys.exit(INTERRUPTED_EXIT)
    finally:
        gc.freeze()
