"""One video of a batch, run wherever the executor puts it (this process, a worker, a Dask node).

Models are loaded once per process and reused for every video it runs.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from mtvideo.batch.discover import VideoJob
from mtvideo.errors import MtvideoError

log = logging.getLogger(__name__)

_MODELS: dict[str, object] = {}


@dataclass
class JobResult:
    """What happened to one video (one row of ``batch_report.csv``)."""

    video: str
    status: str  # done | skipped | failed
    frames: int = 0
    people: int = 0
    seconds: float = 0.0
    error: str = ""
    output_dir: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


def settings_for(settings_dict: dict, out_dir: Path):
    """The batch's settings (as ``ProcessSettings.as_dict`` sent them) for one output folder."""
    from mtvideo.pipeline.settings import ProcessSettings

    return ProcessSettings.from_dict(settings_dict).with_output_dir(out_dir)


def _models(settings) -> object:
    from mtvideo.pipeline import Models

    key = repr(settings.with_output_dir(None).as_dict())
    if key not in _MODELS:
        _MODELS.clear()
        _MODELS[key] = Models.load(settings)
    return _MODELS[key]


def run_job(
    job: VideoJob,
    settings_dict: dict,
    out_root: Path,
    settings_sha256: str,
    versions: dict,
    progress: Callable[[int, int], None] | None = None,
    force: bool = False,
) -> JobResult:
    """Process one video (its manifest is part of its output set); errors become a ``failed``
    result. ``settings_sha256`` and ``versions`` are what the batch compared the manifest with;
    ``force`` overrides the refusals that ``--force`` overrides for a single video (poses of
    another video, another input's set under the same stem)."""
    from mtvideo.pipeline import process_video

    out_dir = Path(out_root) / job.rel.parent
    t0 = time.perf_counter()
    try:
        settings = settings_for(settings_dict, out_dir)
        result = process_video(job.path, settings, _models(settings), progress, force)
        return JobResult(
            job.name,
            "done",
            result.frames,
            result.tracks,
            time.perf_counter() - t0,
            "",
            str(out_dir),
        )
    except MtvideoError as exc:
        return JobResult(
            job.name,
            "failed",
            seconds=time.perf_counter() - t0,
            error=str(exc),
            output_dir=str(out_dir),
        )
    except Exception as exc:  # a bug must not stop the batch; keep the trace in the log
        log.debug("%s failed:\n%s", job.path, traceback.format_exc())
        message = f"{job.path}: internal error {type(exc).__name__}: {exc}"
        return JobResult(
            job.name,
            "failed",
            seconds=time.perf_counter() - t0,
            error=" ".join(message.split()),
            output_dir=str(out_dir),
        )
