"""Per-video manifests: what makes a finished output reusable on a re-run.

The manifest (``<stem>.manifest.json``) is the last file of a video's output set (see
:mod:`mtvideo.pipeline.outputs`). It records the input's size and SHA-256, a hash of the settings
that change the outputs, the SHA-256 of every other input file that decides them (poses, camera,
pose weights, model checkpoint: ``ProcessSettings.input_files``), the versions involved and each
output's size. A re-run skips a video only when all of that still matches; anything else (changed
input, other settings, an edited or swapped input file, new version, an output missing or of
another size, no manifest because the run was interrupted) is redone.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from mtvideo import __version__
from mtvideo.io_utils import file_digest

if TYPE_CHECKING:
    from mtvideo.pipeline.settings import ProcessSettings

MANIFEST_VERSION = 2  # 2: the input files' hashes


def versions_for(settings: ProcessSettings) -> dict:
    """Versions that make outputs differ: mtvideo and the pose backend (the weights of the
    networks are input files, hashed by ``settings.input_digests()``)."""
    return {"mtvideo": __version__, "pose": settings.pose.backend}


def settings_hash(settings: dict) -> str:
    """Hash of the settings that change the outputs (``ProcessSettings.manifest_dict``)."""
    relevant = {k: v for k, v in settings.items() if k != "extra"}
    return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=str).encode()).hexdigest()


@dataclass(frozen=True)
class Manifest:
    input_size: int
    input_sha256: str
    settings_sha256: str
    versions: dict
    outputs: dict  # file name -> size in bytes
    input_files: dict = field(default_factory=dict)  # name -> {"path", "sha256"}
    input_name: str = ""  # the video's file name: another input of the same stem is refused

    def to_json(self) -> dict:
        return {
            "manifest_version": MANIFEST_VERSION,
            "input_size": self.input_size,
            "input_sha256": self.input_sha256,
            "settings_sha256": self.settings_sha256,
            "versions": self.versions,
            "outputs": self.outputs,
            "input_files": self.input_files,
            "input_name": self.input_name,
        }


def manifest_path(summary_path: Path) -> Path:
    return summary_path.with_name(summary_path.name.replace(".summary.json", ".manifest.json"))


def input_files_record(settings: ProcessSettings) -> dict:
    """What the manifest records of each input file: its path and SHA-256."""
    files, digests = settings.input_files(), settings.input_digests()
    return {name: {"path": str(path), "sha256": digests[name]} for name, path in files.items()}


def is_complete(
    path: Path,
    video: Path,
    settings_sha256: str,
    versions: dict,
    inputs: dict[str, str | None] | None = None,
) -> tuple[bool, str]:
    """Whether the outputs recorded by the manifest at ``path`` are complete and current.
    ``inputs`` are the input files' digests now (``ProcessSettings.input_digests``)."""
    if not path.is_file():
        return False, "no manifest"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return False, "unreadable manifest"
    if data.get("manifest_version") != MANIFEST_VERSION:
        return False, "old manifest"
    if data.get("input_name", video.name) != video.name:
        return False, f"outputs of another input, {data.get('input_name')}"
    if data.get("settings_sha256") != settings_sha256:
        return False, "settings changed"
    if data.get("versions") != versions:
        return False, "versions changed"
    recorded = {k: (v or {}).get("sha256") for k, v in (data.get("input_files") or {}).items()}
    for name in sorted(set(recorded) | set(inputs or {})):
        if recorded.get(name) != (inputs or {}).get(name):
            return False, f"input file {name} changed"
    try:
        size = video.stat().st_size
    except OSError:
        return False, "input unreadable"
    if data.get("input_size") != size:
        return False, "input changed"
    for name, out_size in (data.get("outputs") or {}).items():
        out = path.with_name(name)
        if not out.is_file() or out.stat().st_size != out_size:
            return False, f"output {name} missing or incomplete"
    if data.get("input_sha256") != file_digest(video):
        return False, "input changed"
    return True, "complete"
