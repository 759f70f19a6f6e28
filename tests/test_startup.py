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


def test_a_run_with_a_camera_file_imports_no_scipy(
    tmp_path, short_poses, example_clip, example_camera
):
    """``process`` with a camera file needs no SciPy: the tracker's assignment solver is its own
    (``scipy.optimize`` costs up to a second of CPU, competing with the pose network for the GIL;
    self-calibration and the evaluation commands still use SciPy)."""
    code = (
        "from pathlib import Path\n"
        "from mtvideo.pipeline import ProcessSettings, process_video\n"
        "from mtvideo.pipeline.settings import CameraSettings, OutputSettings, PoseSettings\n"
        "s = ProcessSettings(\n"
        f"    output=OutputSettings(dir=Path({str(tmp_path / 'out')!r}), video=False),\n"
        f"    pose=PoseSettings(poses_file=Path({str(short_poses)!r})),\n"
        f"    camera=CameraSettings(file=Path({str(example_camera)!r})),\n"
        ")\n"
        f"r = process_video(Path({str(example_clip)!r}), s)\n"
        "assert r.rows > 0\n"
    )
    loaded = _imported_after(code)
    assert "scipy" not in loaded and "scipy.optimize" not in loaded
