"""Shared fixtures: where the real data lives.

The real data sets sit in ``../shared/data`` beside the repository (CI lays a copy there too);
the example clip is copied into ``examples/`` because the README demo needs it on a fresh clone.
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
EXAMPLES = REPO / "examples"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"real data folder missing: {SHARED_DATA} (expected ../shared/data)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def example_clip() -> Path:
    return EXAMPLES / "campus_walk.mp4"


@pytest.fixture(scope="session")
def example_camera() -> Path:
    return EXAMPLES / "campus_walk.camera.json"


@pytest.fixture(scope="session")
def short_poses(tmp_path_factory, example_clip) -> Path:
    """Real YOLO11n-pose poses of the example clip's first 3 s (21 frames), for tests of the stages
    after the pose network (``process --poses``)."""
    from typer.testing import CliRunner

    from mtvideo.cli import app

    out = tmp_path_factory.mktemp("short_poses") / "campus_walk.poses.jsonl"
    args = ["poses", str(example_clip), "-o", str(out), "--pose", "yolo", "--end", "3"]
    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(autouse=True)
def _sigint_left_as_found():
    """Every test leaves SIGINT as it found it: a child process inherits an ignored or blocked
    SIGINT across exec, and the Ctrl-C tests (tests/test_reliability_interrupt.py) would then
    start an ``mtvideo`` that never sees the Ctrl-C."""
    before = signal.getsignal(signal.SIGINT)
    blocked = signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])
    yield
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN and before is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, before)
        pytest.fail(f"the test left SIGINT ignored (its handler was {before!r})")
    if not blocked and signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
        pytest.fail("the test left SIGINT blocked in the main thread")
