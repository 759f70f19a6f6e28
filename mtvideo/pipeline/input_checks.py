"""Checks of a run's inputs against each other and the output folder, made before any work.

Each refuses, in one line naming the file, a run whose outputs would be silently wrong: poses
made from another video (its sidecar names a file of another size), an output set that another
input of the same stem wrote, and output names the file system cannot hold. ``force`` overrides
the first two (the user says the poses or the replacement are meant); nothing overrides a name
that cannot be written.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from mtvideo.errors import InputError

#: the random part of a temporary file's name (:func:`tempfile.mkstemp`)
_RANDOM = 8


def temp_name(name: str) -> str:
    """The form of the temporary name :func:`mtvideo.io_utils.temp_beside` gives a file
    ``name``: ``.<name>.<random>.part<suffix>``."""
    return f".{name}.{'x' * _RANDOM}.part{os.path.splitext(name)[1]}"


def longest_output_name(stem: str) -> int:
    """Bytes of the longest name an output set of ``stem`` uses, temporary names included. A
    sink may save atomically into its own temporary file (the BEV plot, the people tables do):
    each output is counted with a temporary name of its temporary name."""
    from mtvideo.pipeline.sinks import sink_specs

    names = [temp_name(temp_name(stem + spec.suffix)) for spec in sink_specs()]
    return max(len(os.fsencode(name)) for name in names)


def check_poses_video(poses_file: Path, video: Path, force: bool = False) -> None:
    """Refuse a poses file whose ``.meta.json`` sidecar names a video of another size. The size
    decides: a renamed or copied video keeps it (and is accepted), another video practically
    never has it. Files without a sidecar (OpenPifpaf's own output) are taken as they are."""
    from mtvideo.pose.run import metadata_path

    sidecar = metadata_path(poses_file)
    if force or not sidecar.is_file():
        return
    try:
        source = json.loads(sidecar.read_text(encoding="utf-8")).get("video") or {}
        name, size = Path(str(source["path"])).name, int(source["size_bytes"])
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return  # a sidecar from another tool: nothing to compare
    actual = video.stat().st_size
    if size != actual:
        raise InputError(
            f"poses file was made from another video, {name} ({size} bytes), not from "
            f"{video.name} ({actual} bytes); --force uses it anyway",
            poses_file,
        )


def manifest_input(manifest: Path) -> str | None:
    """The input file name an existing output set's manifest names (None: no such manifest)."""
    try:
        data = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    name = data.get("input_name") if isinstance(data, dict) else None
    return name if isinstance(name, str) else None


def check_stem_clash(video: Path, manifest: Path, force: bool = False) -> None:
    """Refuse to replace an output set that another input with the same stem wrote (``clip.mkv``
    then ``clip.avi`` into one folder), unless ``force``."""
    other = manifest_input(manifest)
    if force or other is None or other == video.name:
        return
    stem = manifest.name.removesuffix(".manifest.json")
    raise InputError(
        f"the outputs {manifest.parent / stem}.* come from another input, {other}; "
        "use another --output, rename one, or --force to replace them",
        video,
    )


def check_name_length(video: Path, folder: Path) -> None:
    """Refuse at the start a video whose output names (with their temporary forms) would be
    longer than the output folder's file system allows (NAME_MAX, usually 255 bytes)."""
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    stem_bytes = len(os.fsencode(video.stem))
    longest = longest_output_name(video.stem)
    if longest > name_max:
        room = stem_bytes - (longest - name_max)
        raise InputError(
            f"file name too long for its outputs: its stem has {stem_bytes} bytes, at most "
            f"{room} fit in {folder}; rename the file",
            video,
        )
