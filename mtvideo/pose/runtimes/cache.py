"""The cache of compiled pose models: one folder per weights, input shape and runtime version.

A compiled model lives in ``<weights folder>/<weights stem>.compiled/<key>/`` (or, when that
folder cannot be written, in ``<mtvideo cache>/pose/<key>/``). The key names the runtime, its
version, the input shape and the start of the weights' SHA-256; ``cache.json`` in the folder
holds the full key and the SHA-256 of every file. It is written last, inside a temporary folder
that is renamed into place, so a folder without a matching ``cache.json`` (an export that was
interrupted, a file changed since) is never loaded: it is rebuilt.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from mtvideo import paths
from mtvideo.io_utils import file_digest

LOG = logging.getLogger(__name__)

MANIFEST = "cache.json"


@dataclass(frozen=True)
class CacheKey:
    """What a compiled model depends on: a change of any field is another cache entry."""

    runtime: str
    runtime_version: str
    exporter_version: str
    weights_sha256: str
    height: int
    width: int
    precision: str = "fp32"

    @property
    def folder_name(self) -> str:
        # the full version is in cache.json; its first word keeps the name short
        version = self.runtime_version.split("-")[0].replace("/", "_").replace(" ", "_")
        shape = f"{self.width}x{self.height}"
        return f"{self.runtime}-{version}-{self.precision}-{shape}-{self.weights_sha256[:16]}"


def cache_roots(weights: Path) -> list[Path]:
    """Where compiled models of ``weights`` may live, in order of preference."""
    return [weights.parent / f"{weights.stem}.compiled", paths.cache_dir() / "pose"]


def _file_hashes(folder: Path) -> dict[str, str]:
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != MANIFEST)
    return {p.relative_to(folder).as_posix(): file_digest(p) for p in files}


def valid_entry(folder: Path, key: CacheKey) -> bool:
    """True when ``folder`` holds a complete model for ``key``, every file as it was written."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    if not isinstance(manifest, dict) or manifest.get("key") != asdict(key):
        return False
    try:
        return manifest.get("files") == _file_hashes(folder) and bool(manifest["files"])
    except OSError:
        return False


def find_entry(weights: Path, key: CacheKey) -> Path | None:
    """The folder of a valid cached model for ``key``, or ``None``."""
    for root in cache_roots(weights):
        folder = root / key.folder_name
        if folder.is_dir() and valid_entry(folder, key):
            return folder
    return None


def _writable_root(weights: Path) -> Path:
    errors = []
    for root in cache_roots(weights):
        try:
            root.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=root):
                pass
            return root
        except OSError as exc:
            errors.append(f"{root}: {exc.strerror or exc}")
    raise OSError("no writable cache folder for the compiled model (" + "; ".join(errors) + ")")


def build_entry(weights: Path, key: CacheKey, export: Callable[[Path], None]) -> Path:
    """Export into a temporary folder with ``export(folder)``, then rename it into place.

    A stale or broken folder of the same key is replaced. When another process finished the same
    entry first, its folder is kept and returned.
    """
    root = _writable_root(weights)
    final = root / key.folder_name
    tmp = Path(tempfile.mkdtemp(prefix=f".{key.folder_name}.", dir=root))
    try:
        export(tmp)
        manifest = {"key": asdict(key), "files": _file_hashes(tmp)}
        if not manifest["files"]:
            raise OSError(f"the {key.runtime} export wrote no files")
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
        if final.exists():
            if valid_entry(final, key):  # another process was quicker
                return final
            LOG.info("pose runtime: replacing the broken cached model %s", final)
            shutil.rmtree(final, ignore_errors=True)
        try:
            os.rename(tmp, final)
        except OSError:
            if final.is_dir() and valid_entry(final, key):
                return final
            raise
        return final
    finally:
        with contextlib.suppress(OSError):
            if tmp.exists():
                shutil.rmtree(tmp)
