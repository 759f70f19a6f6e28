"""The batch's own outputs: ``batch_report.csv``, the combined ``all_tracks`` tables and the
folder's ``report.html``."""

from __future__ import annotations

import contextlib
import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING

from mtvideo.batch.discover import VideoJob, output_stem
from mtvideo.batch.job import JobResult
from mtvideo.io_utils import atomic_open, atomic_path

if TYPE_CHECKING:
    from mtvideo.pipeline.settings import ProcessSettings

REPORT_COLUMNS = ("video", "status", "frames", "people", "seconds", "error")


def write_report(path: Path, results: list[JobResult]) -> None:
    with atomic_open(path) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(REPORT_COLUMNS)
        for r in results:
            writer.writerow([r.video, r.status, r.frames, r.people, f"{r.seconds:.2f}", r.error])


def write_combined(
    out_root: Path, jobs: list[VideoJob], results: list[JobResult], settings: ProcessSettings
) -> dict[str, Path]:
    """Every combined table of the sink registry (``all_tracks.csv``, ...) over the complete
    videos, each with a leading ``video`` column; a table this run does not write is removed, so
    the combined tables always agree with the per-video ones."""
    from mtvideo.pipeline.sinks import sink_specs

    ok = [job for job, r in zip(jobs, results, strict=True) if r.status in ("done", "skipped")]
    written: dict[str, Path] = {}
    for spec in sink_specs():
        if spec.combined is None:
            continue
        target = out_root / spec.combined
        if not ok or not spec.enabled(settings):
            with contextlib.suppress(FileNotFoundError):
                target.unlink()
            continue
        sources = [(job.name, out_root / f"{output_stem(job)}{spec.suffix}") for job in ok]
        combine = {".parquet": _combine_parquet, ".html": _combine_html}.get(
            target.suffix, _combine_csv
        )
        combine(target, sources)
        written[spec.key] = target
    return written


def _combine_html(target: Path, sources: list[tuple[str, Path]]) -> None:
    """The folder report: one line per video, totals, links (:mod:`mtvideo.report.folder`)."""
    from mtvideo.report.folder import write_folder_report

    write_folder_report(target, sources)


def _combine_parquet(target: Path, sources: list[tuple[str, Path]]) -> None:
    """Streams one video at a time, so memory stays that of the largest video."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    with atomic_path(target) as tmp:
        writer = None
        try:
            for name, src in sources:
                table = pq.read_table(src)
                table = table.add_column(0, "video", pa.array([name] * table.num_rows))
                if writer is None:
                    writer = pq.ParquetWriter(str(tmp), table.schema, compression="zstd")
                writer.write_table(table)
        finally:
            if writer is not None:
                writer.close()


def _combine_csv(target: Path, sources: list[tuple[str, Path]]) -> None:
    """Streams the sources' lines as they are, each behind its video's name: the per-video CSVs
    come from :mod:`csv` already, so only the name needs quoting."""
    with atomic_open(target) as out:
        header_done = False
        for name, src in sources:
            with open(src, encoding="utf-8", newline="") as fh:
                header = fh.readline().rstrip("\n")
                if not header_done:
                    out.write("video," + header + "\n")
                    header_done = True
                field = _csv_field(name)
                for line in fh:
                    out.write(f"{field},{line}")


def _csv_field(text: str) -> str:
    """``text`` as one CSV field, quoted by :mod:`csv` as the tables' own writer quotes."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([text])
    return buffer.getvalue()[:-1]
