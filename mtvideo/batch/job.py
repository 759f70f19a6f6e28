"""One video of a batch, run wherever the executor puts it (this process, a worker, a Dask node).

Models are loaded once per process and reused for every video it runs.
"""

from __future__ import annotations

import contextlib
import logging
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from mtvideo.batch.discover import VideoJob
from mtvideo.batch.manifest import Manifest, file_sha256, manifest_path, write_manifest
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
    from mtvideo.pipeline.settings import ProcessSettings

    values = dict(settings_dict)
    for key in ("camera", "model", "poses_file"):
        if values.get(key) is not None:
            values[key] = Path(values[key])
    values["formats"] = tuple(values["formats"])
    values["output_dir"] = out_dir
    return ProcessSettings(**values)


def _models(settings) -> object:
    from mtvideo.pipeline import Models

    key = repr(sorted((k, str(v)) for k, v in settings.as_dict().items() if k != "output_dir"))
    if key not in _MODELS:
        _MODELS.clear()
        _MODELS[key] = Models.load(settings)
    return _MODELS[key]


def remove_stale_parts(out_dir: Path, stem: str) -> None:
    """Delete temporary files an interrupted run of this video left behind."""
    if out_dir.is_dir():
        for part in out_dir.glob(f".{stem}.*.part*"):
            with contextlib.suppress(OSError):
                part.unlink()


def run_job(
    job: VideoJob,
    settings_dict: dict,
    out_root: Path,
    settings_sha256: str,
    versions: dict,
    progress: Callable[[int, int], None] | None = None,
) -> JobResult:
    """Process one video and write its manifest; errors become a ``failed`` result."""
    from mtvideo.pipeline import output_paths, process_video

    out_dir = Path(out_root) / job.rel.parent
    t0 = time.perf_counter()
    try:
        settings = settings_for(settings_dict, out_dir)
        remove_stale_parts(out_dir, job.path.stem)
        input_sha = file_sha256(job.path) if job.path.is_file() else ""
        result = process_video(job.path, settings, _models(settings), progress)
        paths = output_paths(job.path, settings)
        outputs = {p.name: p.stat().st_size for p in paths.values()}
        manifest = Manifest(
            input_size=job.path.stat().st_size,
            input_sha256=input_sha,
            settings_sha256=settings_sha256,
            versions=versions,
            outputs=outputs,
        )
        write_manifest(manifest_path(paths["summary"]), manifest)
        return JobResult(job.name, "done", result.frames, result.tracks,
                         time.perf_counter() - t0, "", str(out_dir))  # fmt: skip
    except MtvideoError as exc:
        return JobResult(job.name, "failed", seconds=time.perf_counter() - t0, error=str(exc),
                         output_dir=str(out_dir))  # fmt: skip
    except Exception as exc:  # a bug must not stop the batch; keep the trace in the log
        log.debug("%s failed:\n%s", job.path, traceback.format_exc())
        message = f"{job.path}: internal error {type(exc).__name__}: {exc}"
        return JobResult(job.name, "failed", seconds=time.perf_counter() - t0,
                         error=" ".join(message.split()), output_dir=str(out_dir))  # fmt: skip
