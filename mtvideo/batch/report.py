"""The batch's own outputs: ``batch_report.csv`` and the combined ``all_tracks`` tables."""

from __future__ import annotations

import csv
from pathlib import Path

from mtvideo.batch.discover import VideoJob, output_stem
from mtvideo.batch.job import JobResult
from mtvideo.io_utils import atomic_open, atomic_path

REPORT_COLUMNS = ("video", "status", "frames", "people", "seconds", "error")


def write_report(path: Path, results: list[JobResult]) -> None:
    with atomic_open(path) as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(REPORT_COLUMNS)
        for r in results:
            writer.writerow([r.video, r.status, r.frames, r.people, f"{r.seconds:.2f}", r.error])


def write_combined(
    out_root: Path, jobs: list[VideoJob], results: list[JobResult], formats: tuple[str, ...]
) -> dict[str, Path]:
    """Concatenate the per-video tables of every complete video, with a leading ``video`` column.

    Streams one video at a time, so memory stays that of the largest video.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    ok = [(job, r) for job, r in zip(jobs, results, strict=True) if r.status in ("done", "skipped")]
    written: dict[str, Path] = {}
    if not ok:
        return written
    if "parquet" in formats:
        target = out_root / "all_tracks.parquet"
        with atomic_path(target) as tmp:
            writer = None
            try:
                for job, _ in ok:
                    table = pq.read_table(out_root / f"{output_stem(job)}.tracks.parquet")
                    table = table.add_column(0, "video", pa.array([job.name] * table.num_rows))
                    if writer is None:
                        writer = pq.ParquetWriter(str(tmp), table.schema, compression="zstd")
                    writer.write_table(table)
            finally:
                if writer is not None:
                    writer.close()
        written["parquet"] = target
    if "csv" in formats:
        target = out_root / "all_tracks.csv"
        with atomic_open(target) as out:
            header_done = False
            for job, _ in ok:
                src = out_root / f"{output_stem(job)}.tracks.csv"
                with open(src, encoding="utf-8") as fh:
                    header = fh.readline().rstrip("\n")
                    if not header_done:
                        out.write("video," + header + "\n")
                        header_done = True
                    name = _csv_field(job.name)
                    for line in fh:
                        out.write(f"{name},{line}")
        written["csv"] = target
    return written


def _csv_field(text: str) -> str:
    if any(c in text for c in ',"\n'):
        return '"' + text.replace('"', '""') + '"'
    return text
