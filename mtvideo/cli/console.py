"""The CLI's consoles: results to stdout, progress and errors to stderr.

``soft_wrap`` keeps every error on one line however narrow the terminal.
"""

from __future__ import annotations

from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

#: the exit status of a run stopped by Ctrl-C (128 + SIGINT), as shells report it
INTERRUPTED_EXIT = 130

console = Console(highlight=False, soft_wrap=True)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def print_error(message: object) -> None:
    """Print ``error: <message>`` on stderr (the message is not parsed as markup)."""
    err_console.print(f"[bold red]error:[/] {escape(str(message))}")


def progress_bar(*fields: str, transient: bool = False) -> Progress:
    """The one progress display of every long command, on stderr: description, bar, done/total,
    then ``fields`` (text columns that may use ``{task.fields[...]}``), elapsed time and ETA."""
    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        *(TextColumn(f) for f in fields),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=err_console,
        transient=transient,
    )
