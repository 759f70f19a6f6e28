"""Reading what ``mtvideo process`` wrote: ``<stem>.tracks.csv`` and the ``<stem>.summary.json``
beside it (for the frame rate and the camera the run used)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mtvideo.camera import Camera
from mtvideo.errors import InputError
from mtvideo.outputs import schema

REQUIRED = (
    "frame",
    "time_s",
    "track_id",
    "x1",
    "y1",
    "x2",
    "y2",
    "bev_x_m",
    "bev_y_m",
    "loc_sigma_m",
    "predicted",
)
PRED_COLUMNS = tuple(
    f"pred{k}_{axis}_m" for k in range(1, schema.PRED_STEPS + 1) for axis in ("x", "y")
)


@dataclass(frozen=True, eq=False)
class ToolTracks:
    """The table as float64 columns (empty cells are NaN), rows in file order."""

    columns: dict[str, np.ndarray]
    path: Path
    summary: dict | None = field(default=None)

    def __len__(self) -> int:
        return len(self.columns["frame"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def frames(self) -> np.ndarray:
        return self.columns["frame"].astype(np.int64)

    @property
    def ids(self) -> np.ndarray:
        return self.columns["track_id"].astype(np.int64)

    @property
    def boxes_xyxy(self) -> np.ndarray:
        return np.stack([self.columns[c] for c in ("x1", "y1", "x2", "y2")], axis=1)

    @property
    def bev(self) -> np.ndarray:
        return np.stack([self.columns["bev_x_m"], self.columns["bev_y_m"]], axis=1)

    def predictions(self) -> np.ndarray:
        """(K, 6, 2) predicted positions (NaN where the row has none)."""
        if not all(c in self.columns for c in PRED_COLUMNS):
            return np.full((len(self), schema.PRED_STEPS, 2), np.nan)
        flat = np.stack([self.columns[c] for c in PRED_COLUMNS], axis=1)
        return flat.reshape(len(self), schema.PRED_STEPS, 2)

    def keypoints(self) -> np.ndarray | None:
        """(K, 17, 3) keypoints in image pixels + confidence, or None without the columns."""
        names = [name for name, _ in schema.KEYPOINT_COLUMNS]
        if not all(n in self.columns for n in names):
            return None
        return np.stack([self.columns[n] for n in names], axis=1).reshape(len(self), 17, 3)

    def summary_camera(self) -> Camera | None:
        """The camera the run used, from its summary (None without a summary)."""
        cam = (self.summary or {}).get("camera")
        if not isinstance(cam, dict):
            return None
        try:
            K = np.asarray(cam["K"], np.float64)
            R = np.asarray(cam["R_world_from_cam"], np.float64)
            C = np.asarray(cam["camera_center_world_m"], np.float64)
            dist = cam.get("dist")
            size = cam.get("image_size")
        except (KeyError, TypeError, ValueError):
            return None
        if K.shape != (3, 3) or R.shape != (3, 3) or C.shape != (3,):
            return None
        return Camera(
            K=K,
            R_world_from_cam=R,
            center_world=C,
            dist=None if dist is None else np.asarray(dist, np.float64),
            image_size=None if size is None else (int(size[0]), int(size[1])),
            source=str(cam.get("source", "summary")),
            pose_known=bool(cam.get("pose_known", True)),
        )

    def summary_fps(self) -> float | None:
        fps = ((self.summary or {}).get("input") or {}).get("fps_used")
        return float(fps) if isinstance(fps, int | float) and fps > 0 else None

    def summary_frames(self) -> int | None:
        n = ((self.summary or {}).get("counts") or {}).get("frames")
        return int(n) if isinstance(n, int) and n > 0 else None


def summary_path(tracks_csv: Path) -> Path:
    """``<stem>.summary.json`` beside ``<stem>.tracks.csv``."""
    name = tracks_csv.name
    stem = name[: -len(".tracks.csv")] if name.endswith(".tracks.csv") else tracks_csv.stem
    return tracks_csv.with_name(f"{stem}.summary.json")


def read_tracks_csv(path: str | Path, summary: bool = True) -> ToolTracks:
    """Read a tracks CSV (and its summary when present); one-line :class:`InputError` otherwise."""
    path = Path(path)
    if not path.is_file():
        raise InputError("tracks file not found", path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise InputError("tracks file is empty", path)
            missing = [c for c in REQUIRED if c not in header]
            if missing:
                raise InputError(
                    f"missing column(s) {', '.join(missing)}; expected the tracks CSV that "
                    "`mtvideo process` writes",
                    path,
                )
            rows = list(reader)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read tracks file ({exc.__class__.__name__})", path) from exc
    data = np.full((len(rows), len(header)), np.nan)
    for i, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise InputError(f"line {i}: {len(row)} values for {len(header)} columns", path)
        for j, cell in enumerate(row):
            if cell:
                try:
                    data[i - 2, j] = float(cell)
                except ValueError:
                    raise InputError(
                        f"line {i}: not a number in column {header[j]!r}", path
                    ) from None
    columns = {name: data[:, j] for j, name in enumerate(header)}
    for name in ("frame", "time_s", "track_id"):
        if not np.isfinite(columns[name]).all():
            raise InputError(f"column {name!r} has empty cells", path)
    meta = None
    side = summary_path(path)
    if summary and side.is_file():
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read the run's summary ({exc})", side) from None
        if not isinstance(meta, dict):
            meta = None
    return ToolTracks(columns, path, meta)
