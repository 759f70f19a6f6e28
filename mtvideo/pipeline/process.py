"""The main job: a video in; trajectories, an annotated MP4, a BEV plot and a summary out.

Data flows one way: frames (:mod:`mtvideo.video`) → people (:mod:`mtvideo.pose`) → tracks
(:mod:`mtvideo.tracking`) → trajectories (:mod:`mtvideo.model`, localized and predicted, per frame
from each track's last 4 steps at 2 Hz) → writers and renderer (:mod:`mtvideo.outputs`).
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mtvideo import __version__
from mtvideo.camera import Camera
from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open
from mtvideo.outputs import schema
from mtvideo.outputs.tables import CsvSink, ParquetSink
from mtvideo.pipeline.fusion import fuse_distance, ground_distance
from mtvideo.pipeline.history import OBS_STEPS, STEP_S, TrackHistory
from mtvideo.pipeline.settings import ProcessSettings
from mtvideo.pipeline.stages import ReadAhead, WriteBehind
from mtvideo.video import VideoReader, VideoWriter

log = logging.getLogger(__name__)

STAGES = ("decode", "pose", "track", "model", "render", "write")


@dataclass
class Models:
    """The networks, loaded once and reused for every video (per batch worker)."""

    mt: Any
    pose: Any | None  # PoseSelection, or None when poses come from a file
    mt_source: str = "shipped"

    @classmethod
    def load(cls, settings: ProcessSettings) -> Models:
        from mtvideo.model import load_model

        mt = load_model(settings.model, device=_torch_device(settings.device))
        pose = None
        if settings.poses_file is None:
            from mtvideo.pose.select import select_estimator

            opts = {}
            if settings.pose_imgsz is not None:
                opts["imgsz"] = settings.pose_imgsz
            pose = select_estimator(
                settings.pose,
                device=settings.device,
                checkpoint=settings.pose_checkpoint,
                **opts,
            )
        source = "shipped" if settings.model is None else str(settings.model)
        return cls(mt=mt, pose=pose, mt_source=source)


def _torch_device(device: str) -> str:
    if device == "auto":
        import torch

        return "cuda" if torch.cuda.is_available() else "cpu"
    return device


@dataclass
class ProcessResult:
    """What one run produced."""

    video: Path
    outputs: dict[str, Path]
    frames: int
    tracks: int
    rows: int
    seconds: float
    summary: dict = field(default_factory=dict)


def output_paths(video: Path, settings: ProcessSettings) -> dict[str, Path]:
    """Where each output of ``video`` goes (before anything is written)."""
    folder = settings.output_dir if settings.output_dir is not None else video.parent
    stem = video.stem
    paths = {fmt: folder / f"{stem}.tracks.{fmt}" for fmt in settings.formats}
    if settings.video:
        paths["video"] = folder / f"{stem}.annotated.mp4"
    paths["bev"] = folder / f"{stem}.bev.png"
    paths["summary"] = folder / f"{stem}.summary.json"
    return paths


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


class _Trajectories:
    """Localization and prediction for the tracks of one frame (batched across tracks)."""

    def __init__(self, models: Models, camera: Camera, settings: ProcessSettings) -> None:
        self.mt = models.mt
        self.camera = camera
        self.fuse = settings.ground_fusion and camera.pose_known
        self.K = camera.K.astype(np.float32)

    def __call__(self, windows: np.ndarray, lengths: np.ndarray) -> dict[str, np.ndarray]:
        """windows (M, 4, 17, 3) undistorted keypoints, lengths (M,) → per-track quantities."""
        m = len(lengths)
        loc = self.mt.localize(windows, self.K, lengths)
        xyz = loc.xyz_cam.astype(np.float64)  # (M, 4, 3)
        r = loc.distance_m.astype(np.float64)
        b = loc.sigma_m.astype(np.float64)
        if self.fuse:
            flat = windows.reshape(-1, 17, 3)
            height = loc.box_size_m[..., 0].reshape(-1).astype(np.float64)
            rg, sg = ground_distance(self.camera, flat, np.nan_to_num(height, nan=1.72))
            rf, bf = fuse_distance(r.reshape(-1), b.reshape(-1), rg, sg)
            rf = rf.reshape(r.shape)
            scale = np.where(r > 0, rf / np.where(r > 0, r, 1.0), 1.0)
            xyz = xyz * scale[..., None]
            r, b = rf, bf.reshape(b.shape)
        world = self.camera.cam_to_world(xyz)  # (M, 4, 3)
        last = lengths - 1
        idx = np.arange(m)
        bev = world[idx, last, :2]
        speed = np.full(m, np.nan)
        heading = np.full(m, np.nan)
        two = lengths >= 2
        if two.any():
            v = (world[idx[two], last[two], :2] - world[idx[two], last[two] - 1, :2]) / STEP_S
            speed[two] = np.linalg.norm(v, axis=1)
            heading[two] = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
        pred = np.full((m, schema.PRED_STEPS, 2), np.nan)
        full = lengths >= OBS_STEPS
        if full.any():
            obs = world[full][:, :OBS_STEPS, :2].astype(np.float32)
            pred[full] = self.mt.predict(obs)
        gap = np.linalg.norm(pred - self.camera.center_world[:2], axis=-1)  # (M, 6)
        closest_m = np.full(m, np.nan)
        closest_s = np.full(m, np.nan)
        if full.any():
            k = np.nanargmin(np.where(np.isfinite(gap[full]), gap[full], np.inf), axis=1)
            closest_m[full] = gap[full][np.arange(full.sum()), k]
            closest_s[full] = (k + 1) * schema.PRED_DT_S
        return {
            "bev": bev,
            "distance": r[idx, last],
            "sigma": b[idx, last],
            "speed": speed,
            "heading": heading,
            "pred": pred,
            "predicted": full.astype(np.int64),
            "closest_m": closest_m,
            "closest_s": closest_s,
        }


def _frame_columns(frame_index, time_s, tracks, kps_px, traj, with_keypoints) -> dict:
    m = len(tracks)
    cols: dict[str, np.ndarray] = {
        "frame": np.full(m, frame_index, np.int64),
        "time_s": np.full(m, time_s),
        "track_id": tracks.ids,
        "x1": tracks.boxes[:, 0],
        "y1": tracks.boxes[:, 1],
        "x2": tracks.boxes[:, 2],
        "y2": tracks.boxes[:, 3],
        "score": tracks.scores,
        "bev_x_m": traj["bev"][:, 0],
        "bev_y_m": traj["bev"][:, 1],
        "distance_m": traj["distance"],
        "loc_sigma_m": traj["sigma"],
        "speed_mps": traj["speed"],
        "heading_deg": traj["heading"],
        "n_obs": traj["n_obs"],
        "predicted": traj["predicted"],
        "closest_pred_m": traj["closest_m"],
        "closest_pred_s": traj["closest_s"],
    }
    for k in range(schema.PRED_STEPS):
        cols[f"pred{k + 1}_x_m"] = traj["pred"][:, k, 0]
        cols[f"pred{k + 1}_y_m"] = traj["pred"][:, k, 1]
    if with_keypoints:
        flat = kps_px.reshape(m, len(schema.KEYPOINT_COLUMNS))  # m may be 0: an empty frame
        for j, (name, _) in enumerate(schema.KEYPOINT_COLUMNS):
            cols[name] = flat[:, j]
    return cols


def _empty_traj() -> dict[str, np.ndarray]:
    return {
        "bev": np.zeros((0, 2)),
        "distance": np.zeros(0),
        "sigma": np.zeros(0),
        "speed": np.zeros(0),
        "heading": np.zeros(0),
        "pred": np.zeros((0, schema.PRED_STEPS, 2)),
        "predicted": np.zeros(0, np.int64),
        "closest_m": np.zeros(0),
        "closest_s": np.zeros(0),
        "n_obs": np.zeros(0, np.int64),
    }


def _pose_source(reader: VideoReader, models: Models, settings: ProcessSettings):
    """A function frame → people: the backend, or the precomputed poses file."""
    if settings.poses_file is None:
        return models.pose.estimator, models.pose.describe()
    from mtvideo.pose.jsonio import read_poses

    by_frame = {pf.index: pf.people for pf in read_poses(settings.poses_file)}
    if by_frame and max(by_frame) >= reader.info.frame_count:
        raise InputError(
            f"poses file has frame {max(by_frame)} but the video has only "
            f"{reader.info.frame_count} frames",
            settings.poses_file,
        )
    current = {"index": -1}

    def lookup(_image: np.ndarray) -> list:
        return by_frame.get(current["index"], [])

    lookup.current = current  # type: ignore[attr-defined]
    info = {"backend": "file", "path": str(settings.poses_file), "frames": len(by_frame)}
    from mtvideo.pose.run import metadata_path

    sidecar = metadata_path(settings.poses_file)
    if sidecar.is_file():
        with contextlib.suppress(OSError, ValueError, AttributeError):
            meta = json.loads(sidecar.read_text(encoding="utf-8"))
            info["source_backend"] = (meta.get("pose") or {}).get("backend") or meta.get("backend")
    return lookup, info


#: Keypoints below this confidence are treated as missing before localization. The detectors'
#: confidences are not on one scale: the training data (calibrated on OpenPifpaf) drops keypoints
#: under 0.15; YOLO11-pose reaches the same missing rates at about 0.5 (docs/synth.md).
MODEL_KP_THRESHOLD = {"openpifpaf": 0.15, "yolo": 0.5}
DEFAULT_KP_THRESHOLD = 0.15


def model_kp_threshold(pose_info: dict) -> float:
    backend = pose_info.get("source_backend") or pose_info.get("backend")
    return MODEL_KP_THRESHOLD.get(str(backend), DEFAULT_KP_THRESHOLD)


def process_video(
    video: str | Path,
    settings: ProcessSettings | None = None,
    models: Models | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ProcessResult:
    """Run the whole job on one video and write its outputs (atomically, all or nothing).

    Args:
        video: the input file.
        settings: see :class:`ProcessSettings`.
        models: preloaded networks (batch runs reuse them); loaded from ``settings`` if None.
        progress: called as ``progress(frames_done, frames_total)`` after each frame.
    """
    from mtvideo.outputs.plot import plot_bev
    from mtvideo.outputs.render import FrameAnnotator, TrackDrawing
    from mtvideo.tracking import DeepOCSort, TrackerConfig
    from mtvideo.tracking.poses import detections_from_people

    settings = settings or ProcessSettings()
    video = Path(video)
    t_start = time.perf_counter()
    reader = VideoReader(video, fps=settings.fps, start_s=settings.start_s, end_s=settings.end_s)
    size = reader.size
    if settings.camera is not None:
        camera = Camera.from_file(settings.camera, image_size=size)
    else:
        camera = Camera.default(size, settings.hfov_deg, settings.camera_height_m)
    paths = output_paths(video, settings)
    check_output_folder(next(iter(paths.values())).parent)
    models = models or Models.load(settings)
    pose_fn, pose_info = _pose_source(reader, models, settings)
    kp_threshold = model_kp_threshold(pose_info)
    fps = reader.fps
    tracker = DeepOCSort(
        TrackerConfig(det_thresh=settings.det_thresh, appearance=settings.appearance,
                      cmc=settings.cmc),
        fps=fps,
    )  # fmt: skip
    history = TrackHistory(fps)
    trajectories = _Trajectories(models, camera, settings)
    needs_frame = settings.appearance or settings.cmc
    total = reader.expected_frames()
    if total == 0:
        raise InputError("no frames in the selected time window", video)

    meta = {"mtvideo_version": __version__, "video": str(video)}
    sinks: list = []
    writer: VideoWriter | None = None
    render: WriteBehind | None = None
    decode = ReadAhead(reader)
    times = dict.fromkeys(STAGES, 0.0)
    paths_bev: dict[int, list] = {}
    track_spans: dict[int, list[float]] = {}
    n_frames = n_rows = n_pred_rows = 0
    try:
        if "csv" in settings.formats:
            sinks.append(CsvSink(paths["csv"], schema.columns(settings.keypoints)))
        if "parquet" in settings.formats:
            pq_meta = {"mtvideo": json.dumps(meta)}
            sinks.append(ParquetSink(paths["parquet"], schema.columns(True), pq_meta))
        if settings.video:
            writer = VideoWriter(paths["video"], fps=fps, size=size)
            annotator = FrameAnnotator(camera, size, fps)

            def draw_and_write(item) -> None:
                image, drawings = item
                t0 = time.perf_counter()
                out = annotator.draw(image, drawings)
                t1 = time.perf_counter()
                writer.write(out)
                times["render"] += t1 - t0
                times["write"] += time.perf_counter() - t1

            render = WriteBehind(draw_and_write)

        for frame in decode:
            t0 = time.perf_counter()
            if hasattr(pose_fn, "current"):
                pose_fn.current["index"] = frame.index
            people = pose_fn(frame.image)
            t1 = time.perf_counter()
            boxes, scores, kps = detections_from_people(people)
            tracks = tracker.update(boxes, scores, frame.image if needs_frame else None, kps)
            t2 = time.perf_counter()
            kps_px = kps[tracks.det_index] if len(tracks) else np.zeros((0, 17, 3))
            if len(tracks):
                und = kps_px.copy()
                und[..., :2] = camera.undistort_pixels(kps_px[..., :2])
                und[kps_px[..., 2] < kp_threshold] = 0.0
                for tid, k in zip(tracks.ids, und, strict=True):
                    history.add(int(tid), frame.time_s, k)
                wins = [history.window(int(tid), frame.time_s) for tid in tracks.ids]
                windows = np.stack([w for w, _ in wins])
                lengths = np.array([n for _, n in wins], np.int64)
                traj = trajectories(windows, lengths)
                traj["n_obs"] = lengths
            else:
                traj = _empty_traj()
            history.forget_stale(frame.time_s)
            t3 = time.perf_counter()
            cols = _frame_columns(frame.index, frame.time_s, tracks, kps_px, traj,
                                  settings.keypoints)  # fmt: skip
            for sink in sinks:
                if isinstance(sink, ParquetSink) and not settings.keypoints:
                    full = _frame_columns(frame.index, frame.time_s, tracks, kps_px, traj, True)
                    sink.write(full)
                else:
                    sink.write(cols)
            t4 = time.perf_counter()
            for i, tid in enumerate(tracks.ids):
                tid = int(tid)
                paths_bev.setdefault(tid, []).append(traj["bev"][i])
                span = track_spans.setdefault(tid, [frame.time_s, frame.time_s])
                span[1] = frame.time_s
            if render is not None:
                drawings = [
                    TrackDrawing(
                        track_id=int(tid),
                        box=tracks.boxes[i],
                        keypoints=kps_px[i],
                        distance_m=float(traj["distance"][i]),
                        bev_xy=traj["bev"][i],
                        pred_xy=traj["pred"][i] if traj["predicted"][i] else None,
                    )
                    for i, tid in enumerate(tracks.ids)
                ]
                render.submit((frame.image, drawings))
            times["pose"] += t1 - t0
            times["track"] += t2 - t1
            times["model"] += t3 - t2
            times["write"] += t4 - t3
            n_frames += 1
            n_rows += len(tracks)
            n_pred_rows += int(traj["predicted"].sum())
            if progress is not None:
                progress(n_frames, total)
        if n_frames == 0:
            raise InputError("no frame could be decoded in the selected time window", video)
        if render is not None:
            render.finish()
            writer.close()
        for sink in sinks:
            sink.close()
    except BaseException:
        decode.close()
        if render is not None:
            render.close()
        if writer is not None:
            writer.abort()
        for sink in sinks:
            sink.abort()
        raise
    times["decode"] = decode.busy_s

    t_plot = time.perf_counter()
    plot_bev(paths["bev"], {k: np.asarray(v) for k, v in paths_bev.items()}, camera, size,
             title=f"{video.name}: {len(paths_bev)} tracks")  # fmt: skip
    times["write"] += time.perf_counter() - t_plot
    elapsed = time.perf_counter() - t_start
    durations = [b - a for a, b in track_spans.values()]
    summary = {
        "mtvideo_version": __version__,
        "command": sys.argv,
        "input": {**reader.info.as_dict(), "fps_used": fps},
        "settings": settings.as_dict(),
        "pose": {**pose_info, "model_keypoint_threshold": kp_threshold},
        "model": {"source": models.mt_source, **getattr(models.mt, "metadata", {})},
        "camera": camera.describe(),
        "counts": {
            "frames": n_frames,
            "rows": n_rows,
            "tracks": len(track_spans),
            "tracks_longer_than_3s": int(sum(d > 3.0 for d in durations)),
            "rows_with_prediction": n_pred_rows,
        },
        "time_per_frame_s": {k: v / n_frames for k, v in times.items()},
        "wall_time_s": elapsed,
        "frames_per_s": n_frames / elapsed if elapsed > 0 else math.nan,
        "outputs": {k: p.name for k, p in paths.items()},
    }
    with atomic_open(paths["summary"]) as fh:
        json.dump(summary, fh, indent=2, default=_json_default)
        fh.write("\n")
    return ProcessResult(video, paths, n_frames, len(track_spans), n_rows, elapsed, summary)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
