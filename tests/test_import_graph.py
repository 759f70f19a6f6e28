"""The package's import structure: no cycle between subpackages or modules; a light manifest sink.

The graph is static (``ast``), so an import inside a function counts as much as one at the top:
a cycle there still ties two stages together."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mtvideo"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(path: Path) -> set[str]:
    """Every ``mtvideo`` module that ``path`` imports, relative imports resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path.parent)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {name for name in found if name == "mtvideo" or name.startswith("mtvideo.")}


def _subpackage(module: str) -> str | None:
    """``mtvideo.a`` for any module under the subpackage ``mtvideo/a/``; None for top modules."""
    parts = module.split(".")
    if len(parts) < 2 or not (PACKAGE / parts[1]).is_dir():
        return None
    return ".".join(parts[:2])


def subpackage_graph() -> dict[str, set[str]]:
    """Edges between subpackages of ``mtvideo`` (a subpackage's imports of itself left out)."""
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        source = _subpackage(_module_name(path))
        if source is None:
            continue
        targets = {_subpackage(name) for name in _imported(path)}
        graph.setdefault(source, set()).update(t for t in targets if t and t != source)
    return graph


def module_graph() -> dict[str, set[str]]:
    """Edges between the modules of ``mtvideo``; a package's edges to and from its own modules
    are left out (an ``__init__`` that re-exports its modules is not a cycle)."""
    paths = {_module_name(path): path for path in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in paths.items():
        graph[name] = {
            other
            for other in _imported(path)
            if other in paths
            and other != name
            and not name.startswith(f"{other}.")
            and not other.startswith(f"{name}.")
        }
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path that ends where it starts, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_graph_sees_the_pipeline_importing_the_tracker():
    assert "mtvideo.tracking" in subpackage_graph()["mtvideo.pipeline"]


def test_no_import_cycle_between_subpackages():
    cycle = find_cycle(subpackage_graph())
    assert cycle is None, " -> ".join(cycle)


def test_no_import_cycle_between_modules():
    cycle = find_cycle(module_graph())
    assert cycle is None, " -> ".join(cycle)


def test_importing_the_manifest_sink_loads_no_torch():
    code = "import sys, mtvideo.pipeline.sinks.manifest\nprint('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-1] == "False"
