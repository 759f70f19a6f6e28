"""``mtvideo --help``, ``info`` and ``doctor`` stay fast: the CLI imports no heavy library until a
command needs it (torch alone takes seconds to import on a laptop)."""

from __future__ import annotations

import subprocess
import sys

HEAVY = (
    "torch",
    "torchvision",
    "cv2",
    "ultralytics",
    "openpifpaf",
    "matplotlib",
    "pyarrow",
    "trackeval",
    "scipy",
)


def _imported_after(code: str) -> set[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_cli_import_is_light():
    loaded = _imported_after("import mtvideo.cli")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_help_is_light():
    code = (
        "from typer.testing import CliRunner\nfrom mtvideo.cli import app\n"
        "r = CliRunner().invoke(app, ['--help'])\nassert r.exit_code == 0, r.output"
    )
    loaded = _imported_after(code)
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_command_exits_without_a_final_collection():
    """``mtvideo`` freezes its heap before the interpreter shuts down (the final collections
    over torch's objects were two thirds of the shutdown); exit handlers still run after it."""
    code = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
        "sys.argv = ['mtvideo', '--version']\n"
        "from mtvideo.cli import main\nmain()"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-2:] == ["frozen", "True"], out.stdout
