"""What every test of a refused input checks: one ``error:`` line on stderr and no traceback."""

from __future__ import annotations


def one_error_line(result) -> str:
    """The single non-empty stderr line of a CliRunner result, an ``error:`` line; no traceback."""
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in result.output
    return lines[0]
