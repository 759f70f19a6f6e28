"""Shared fixtures: where the real data lives.

The real data sets sit in ``../shared/data`` beside the repository (CI lays a copy there too);
the example clip is copied into ``examples/`` because the README demo needs it on a fresh clone.
"""

from __future__ import annotations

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
