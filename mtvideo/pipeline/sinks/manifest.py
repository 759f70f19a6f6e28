"""``<stem>.manifest.json``, the last file of a set: what makes a finished output set reusable.

It records the input's size and SHA-256, those of the other input files, the hash of the
settings that change the outputs, the versions involved and each output's size (see
:mod:`mtvideo.pipeline.manifest`); single-file and folder runs both skip a video whose manifest
still matches.
"""

from __future__ import annotations

import json
from pathlib import Path

from mtvideo.io_utils import file_digest
from mtvideo.pipeline.manifest import Manifest, input_files_record, settings_hash, versions_for
from mtvideo.pipeline.sinks.base import RunContext, RunRecord
from mtvideo.pipeline.sinks.files import FinalFileSink


def open_manifest(path: Path, ctx: RunContext) -> FinalFileSink:
    video, settings = ctx.video, ctx.settings

    def write(record: RunRecord, tmp: Path) -> None:
        outputs = {
            record.outputs[k].name: record.temps[k].stat().st_size
            for k in record.outputs
            if k != "manifest"
        }
        manifest = Manifest(
            input_size=video.stat().st_size,
            input_sha256=file_digest(video),
            settings_sha256=settings_hash(settings.manifest_dict()),
            versions=versions_for(settings),
            outputs=outputs,
            input_files=input_files_record(settings),
            input_name=video.name,
        )
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(manifest.to_json(), fh, indent=2, sort_keys=True)
            fh.write("\n")

    return FinalFileSink(path, write)
