"""Issue 13, item 3: Ctrl-C while ``process`` is writing ends with exit 130 and one line on stderr,
no traceback (from the parent or from ``--jobs 2`` workers), and no temporary file left.

Ctrl-C in a terminal reaches the whole process group, so the tests start ``mtvideo`` in a session
of its own and send SIGINT to that group once a temporary output file has appeared.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="process groups are POSIX")


def _temporary_files(out: Path) -> list[Path]:
    """Files being written: hidden names (or inside hidden folders) below ``out``."""
    if not out.exists():
        return []
    return [
        p
        for p in out.rglob("*")
        if p.is_file()
        and any(part.startswith(".") for part in p.relative_to(out).parts)
        and "write-test" not in p.name
    ]


def _as_a_terminal_starts_it() -> None:
    """In the child before exec: SIGINT at its default and not blocked, as a shell starts a
    foreground job, whatever the test runner's process inherited or a library left blocked."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt_while_writing(args: list[str], out: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "mtvideo", "-q", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=_as_a_terminal_starts_it)  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not _temporary_files(out):
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    assert _temporary_files(out), "nothing was being written"
    time.sleep(0.5)  # inside the frame loop
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _stderr_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip()]


def test_ctrl_c_single_video(tmp_path, example_clip):
    out = tmp_path / "out"
    result = _interrupt_while_writing(["process", str(example_clip), "-o", str(out), "--pose",
                                       "yolo", "--imgsz", "320", "--end", "15",
                                       "--no-self-calibration"], out)  # fmt: skip
    assert result.returncode == 130, result.stderr
    assert "Traceback" not in result.stderr
    assert _stderr_lines(result) == ["interrupted"], result.stderr
    assert _temporary_files(out) == []
    assert not list(out.glob("*.summary.json"))


def test_ctrl_c_parallel_batch(tmp_path, example_clip):
    tree = tmp_path / "in"
    tree.mkdir()
    for name in ("a.mp4", "b.mp4"):
        shutil.copy(example_clip, tree / name)
    out = tmp_path / "out"
    result = _interrupt_while_writing(["process", str(tree), "-o", str(out), "--jobs", "2",
                                       "--pose", "yolo", "--imgsz", "320", "--end", "15",
                                       "--no-video", "--no-self-calibration"], out)  # fmt: skip
    assert result.returncode == 130, result.stderr
    assert "Traceback" not in result.stderr and "KeyboardInterrupt" not in result.stderr
    assert _stderr_lines(result) == ["interrupted, re-run to resume"], result.stderr
    # the workers end after the parent has reported: on a loaded machine that takes more than
    # a second, so wait for them (up to 15 s) before asking what they left behind
    deadline = time.monotonic() + 15.0
    while _temporary_files(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _temporary_files(out) == []


def test_a_ctrl_c_inside_an_import_is_delivered_again_outside(tmp_path, monkeypatch):
    """The SIGINT handler (the CLI's and every worker's) does not raise inside the import
    machinery (where the interpreter prints "Exception ignored" tracebacks); it sends the signal
    again later."""
    import importlib

    from mtvideo import interrupts

    sent = []
    monkeypatch.setattr(interrupts.os, "kill", lambda pid, sig: sent.append((pid, sig)))
    monkeypatch.setattr(interrupts, "RESIGNAL_S", 0.0)
    (tmp_path / "interrupted_during_import.py").write_text(
        "import signal, sys\n"
        "from mtvideo.interrupts import interrupt_outside_imports\n"
        "interrupt_outside_imports(signal.SIGINT, sys._getframe())\n"
        "REACHED = True\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("interrupted_during_import")
    assert module.REACHED
    deadline = time.time() + 5
    while not sent and time.time() < deadline:
        time.sleep(0.01)
    assert sent == [(os.getpid(), signal.SIGINT)]
    with pytest.raises(KeyboardInterrupt):
        interrupts.interrupt_outside_imports(signal.SIGINT, sys._getframe())
