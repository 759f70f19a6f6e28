"""The outputs of ``mtvideo process``, as a registry of sinks.

Each output is one :class:`SinkSpec`: its key, the file-name suffix after the video's stem, the
function that opens it (by import path, so nothing heavy is imported before a run), when it is
written and the batch's combined table it feeds. Adding an output format is one new module with an
``open_*`` function (see :mod:`mtvideo.pipeline.sinks.base`) and one :func:`register_sink` line.
Finish order is registry order: the summary and the manifest come last.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mtvideo.errors import InputError
from mtvideo.pipeline.sinks.base import RunContext, RunRecord, Sink
from mtvideo.plugins import check_target, entry_point_targets, load_target

if TYPE_CHECKING:
    from mtvideo.pipeline.settings import ProcessSettings

__all__ = [
    "RunContext",
    "RunRecord",
    "Sink",
    "SinkSpec",
    "register_sink",
    "sink_specs",
    "table_formats",
]


def _always(settings: ProcessSettings) -> bool:
    return True


@dataclass(frozen=True)
class SinkSpec:
    """One kind of output file.

    Attributes:
        key: name in ``ProcessResult.outputs`` and summary.json (``csv``, ``video``, ...).
        suffix: after the video's stem, e.g. ``.tracks.csv``.
        target: ``"module:function"``; the function takes (final path, RunContext) → Sink.
        enabled: whether ``settings`` ask for this output.
        combined: the batch's table that concatenates this output over videos (with a leading
            ``video`` column), e.g. ``all_tracks.csv``; None for none.
        table_format: the ``--format`` value that turns this output on, if it is a table.
    """

    key: str
    suffix: str
    target: str
    enabled: Callable[[ProcessSettings], bool] = _always
    combined: str | None = None
    table_format: str | None = None

    def open(self, path: Path, ctx: RunContext) -> Sink:
        return load_target(self.target)(path, ctx)


_SINKS: dict[str, SinkSpec] = {}
#: the report reads the summary and every table, the manifest records every other file's size
_LAST = ("summary", "report", "manifest")


def register_sink(spec: SinkSpec) -> None:
    """Add (or replace) an output; outputs finish in registration order, summary, report and
    manifest last (the manifest records the size of every other file)."""
    check_target(spec.target, "sink")
    _SINKS[spec.key] = spec
    for key in _LAST:  # keep them at the end, in this order
        if key in _SINKS:
            _SINKS[key] = _SINKS.pop(key)


def unregister_sink(key: str) -> None:
    _SINKS.pop(key, None)


def sink_specs() -> tuple[SinkSpec, ...]:
    """Every output in finish order: the registered ones, with the ``mtvideo.sinks`` entry
    points of installed packages (each names a :class:`SinkSpec`) before the summary and the
    manifest; a registered key wins on a clash."""
    specs = dict(_SINKS)
    for key, target in entry_point_targets("mtvideo.sinks").items():
        if key not in specs:
            spec = load_target(target)
            if not isinstance(spec, SinkSpec) or spec.key != key:
                raise InputError(
                    f"entry point mtvideo.sinks {key}: {target} is not a SinkSpec {key!r}"
                )
            specs[key] = spec
    for key in _LAST:
        if key in specs:
            specs[key] = specs.pop(key)
    return tuple(specs.values())


def table_formats() -> tuple[str, ...]:
    """What ``--format`` accepts."""
    return tuple(dict.fromkeys(s.table_format for s in sink_specs() if s.table_format))


def _table(fmt: str) -> Callable[[ProcessSettings], bool]:
    def enabled(settings: ProcessSettings) -> bool:
        return fmt in settings.output.formats

    return enabled


def _video(settings: ProcessSettings) -> bool:
    return settings.output.video


def _zone_table(fmt: str) -> Callable[[ProcessSettings], bool]:
    def enabled(settings: ProcessSettings) -> bool:
        return settings.zones.file is not None and fmt in settings.output.formats

    return enabled


def _report(settings: ProcessSettings) -> bool:
    return settings.output.report


_P = "mtvideo.pipeline.sinks."
register_sink(
    SinkSpec("csv", ".tracks.csv", _P + "tables:open_csv", _table("csv"), "all_tracks.csv", "csv")
)
register_sink(
    SinkSpec(
        "parquet",
        ".tracks.parquet",
        _P + "tables:open_parquet",
        _table("parquet"),
        "all_tracks.parquet",
        "parquet",
    )
)
register_sink(
    SinkSpec(
        "people_csv", ".people.csv", _P + "people:open_people_csv", _table("csv"), "all_people.csv"
    )
)
register_sink(
    SinkSpec(
        "people_parquet",
        ".people.parquet",
        _P + "people:open_people_parquet",
        _table("parquet"),
        "all_people.parquet",
    )
)
for _name in ("crossings", "zones", "occupancy"):
    for _fmt in ("csv", "parquet"):
        register_sink(
            SinkSpec(
                f"{_name}_{_fmt}",
                f".{_name}.{_fmt}",
                f"{_P}zones:open_{_name}_{_fmt}",
                _zone_table(_fmt),
                f"all_{_name}.{_fmt}",
            )
        )
register_sink(SinkSpec("video", ".annotated.mp4", _P + "video:open_video", _video))
register_sink(SinkSpec("bev", ".bev.png", _P + "bev:open_bev"))
register_sink(SinkSpec("summary", ".summary.json", _P + "summary:open_summary"))
register_sink(SinkSpec("manifest", ".manifest.json", _P + "manifest:open_manifest"))
register_sink(SinkSpec("report", ".report.html", _P + "report:open_report", _report, "report.html"))
