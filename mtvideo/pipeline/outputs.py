"""A video's outputs as one set: written under temporary names, committed together or not at all.

:class:`OutputSet` opens every enabled sink of the registry (:mod:`mtvideo.pipeline.sinks`) for a
video, feeds them each frame, finishes them all (the summary and the manifest last) and only then
renames every file into place. A failure at any point, in any stage or sink, discards the new
files and leaves the earlier output set exactly as it was. A committed set replaces the earlier
one whole: outputs that this run does not write (another ``--format``, ``--no-video``) are removed,
so the files beside a video always come from one run.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path

from mtvideo.errors import InputError
from mtvideo.io_utils import remove_leftovers
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.settings import ProcessSettings
from mtvideo.pipeline.sinks import RunContext, RunRecord, Sink, sink_specs
from mtvideo.video.frame import Frame


def output_folder(video: Path, settings: ProcessSettings) -> Path:
    folder = settings.output.dir
    return folder if folder is not None else Path(video).parent


def output_paths(video: str | Path, settings: ProcessSettings) -> dict[str, Path]:
    """Where each output of ``video`` goes, by sink key (before anything is written)."""
    folder, stem = output_folder(Path(video), settings), Path(video).stem
    return {s.key: folder / f"{stem}{s.suffix}" for s in sink_specs() if s.enabled(settings)}


def all_output_paths(video: str | Path, settings: ProcessSettings) -> dict[str, Path]:
    """Every output ``video`` could have, whether or not ``settings`` write it."""
    folder, stem = output_folder(Path(video), settings), Path(video).stem
    return {s.key: folder / f"{stem}{s.suffix}" for s in sink_specs()}


def outputs_current(video: str | Path, settings: ProcessSettings) -> tuple[bool, str]:
    """Whether ``video``'s output set for ``settings`` is complete and current (its manifest
    matches the input, the settings and the versions), and why not."""
    from mtvideo.pipeline.manifest import is_complete, settings_hash, versions_for

    manifest = all_output_paths(video, settings)["manifest"]
    sha = settings_hash(settings.manifest_dict())
    versions = versions_for(settings)
    return is_complete(manifest, Path(video), sha, versions, settings.input_digests())


def discard_leftovers(video: str | Path, settings: ProcessSettings) -> None:
    """Remove the temporary files an interrupted (e.g. killed) run of ``video`` left, also when a
    re-run finds its outputs current and skips it."""
    remove_leftovers(list(all_output_paths(video, settings).values()))


def check_output_folder(folder: Path) -> None:
    """Create ``folder`` if needed and make sure files can be written there."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder ({exc.strerror})", folder) from None
    if not folder.is_dir():
        raise InputError("output path is not a folder", folder)
    probe = folder / f".mtvideo-write-test-{id(folder)}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InputError(f"output folder is not writable ({exc.strerror})", folder) from None


class OutputSet:
    """Every output of one video; a context manager that discards the set on an exception."""

    def __init__(self, video: Path, settings: ProcessSettings) -> None:
        self.paths = output_paths(video, settings)
        self._every = all_output_paths(video, settings)
        check_output_folder(output_folder(video, settings))
        remove_leftovers(list(self._every.values()))  # of an earlier, interrupted run
        self._sinks: dict[str, Sink] = {}
        self.summary: dict = {}

    def open(self, ctx: RunContext) -> OutputSet:
        specs = {s.key: s for s in sink_specs()}
        try:
            for key, path in self.paths.items():
                self._sinks[key] = specs[key].open(path, ctx)
        except BaseException:
            self.abort()
            raise
        return self

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        if exc_type is not None:  # the run failed: discard the new files
            self.abort()

    def sink(self, key: str) -> Sink | None:
        return self._sinks.get(key)

    def write(self, frame: Frame, trajectories: Trajectories | None) -> None:
        for sink in self._sinks.values():
            sink.write(frame, trajectories)

    def commit(self, summarise: Callable[[], dict]) -> None:
        """Finish every sink (``summarise()`` is called just before the summary's turn), then
        rename every file into place and remove the outputs this run does not write."""
        temps = {k: s.temp_path for k, s in self._sinks.items()}
        record = RunRecord(summary={}, outputs=dict(self.paths), temps=temps)
        for key, sink in self._sinks.items():
            if key == "summary":
                record.summary = self.summary = summarise()
            sink.finish(record)
        for sink in self._sinks.values():
            sink.commit()
        self._sinks.clear()
        for key, path in self._every.items():
            if key not in self.paths:
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()

    def abort(self) -> None:
        """Discard every new file. The temporary files go first, all of them, before any sink is
        closed: closing can take a while (a writer thread, a Parquet footer), and a second Ctrl-C
        then must not leave a file behind."""
        sinks = list(self._sinks.values())
        self._sinks.clear()
        for sink in sinks:
            with contextlib.suppress(OSError):
                sink.temp_path.unlink()
        for sink in sinks:
            with contextlib.suppress(Exception):
                sink.abort()
        remove_leftovers(list(self._every.values()))  # a sink interrupted while it opened
