"""``<stem>.summary.json``: input, settings, pose backend, model, camera, counts, timing."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.pipeline.sinks.files import FinalFileSink


def json_default(value: Any) -> Any:
    """JSON for the numpy scalars, arrays and paths a summary holds."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _write(record: RunRecord, tmp: Path) -> None:
    summary = {**record.summary, "outputs": {k: p.name for k, p in record.outputs.items()}}
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(summary, fh, indent=2, default=json_default)
        fh.write("\n")


def open_summary(path: Path, ctx: RunContext) -> FinalFileSink:
    return FinalFileSink(path, _write)
