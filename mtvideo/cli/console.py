"""The CLI's consoles: results to stdout, progress and errors to stderr.

``soft_wrap`` keeps every error on one line however narrow the terminal.
"""

from __future__ import annotations

from rich.console import Console
from rich.markup import escape

console = Console(highlight=False, soft_wrap=True)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def print_error(message: object) -> None:
    """Print ``error: <message>`` on stderr (the message is not parsed as markup)."""
    err_console.print(f"[bold red]error:[/] {escape(str(message))}")
