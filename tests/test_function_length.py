"""No function in ``mtvideo/`` is over 80 lines, counted from its ``def`` line to its last line
(the docstring included): a longer one is read as several steps and is split."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mtvideo"
MAX_LINES = 80
#: the long functions of the self-calibration and the simulator (``mtvideo/calibration``,
#: ``mtvideo/synth``), which that work's own branch splits; an entry that is short again fails
#: the test, so the list only shrinks
NOT_YET_SPLIT: set[tuple[str, str]] = set()


def long_functions(root: Path, limit: int = MAX_LINES) -> list[tuple[str, str, int, int]]:
    """(path, name, def line, lines) of every function or method under ``root`` over ``limit``."""
    found = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > limit:
                    where = path.relative_to(root.parent).as_posix()
                    found.append((where, node.name, node.lineno, lines))
    return found


def test_the_counter_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(80))
    (tmp_path / "m.py").write_text(f"def short():\n    return 1\n\n\ndef long():\n{body}\n")
    assert long_functions(tmp_path) == [(f"{tmp_path.name}/m.py", "long", 5, 81)]


def test_no_function_is_over_80_lines():
    found = long_functions(PACKAGE)
    new = [f"{p}:{line} {name} ({n} lines)" for p, name, line, n in found
           if (p, name) not in NOT_YET_SPLIT]  # fmt: skip
    assert not new, new
    split = NOT_YET_SPLIT - {(p, name) for p, name, _, _ in found}
    assert not split, f"short now, remove from NOT_YET_SPLIT: {sorted(split)}"
