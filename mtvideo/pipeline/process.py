"""The main job: a video in; trajectories, an annotated MP4, a BEV plot and a summary out.

Data flows one way: frames (:mod:`mtvideo.video`) → people (:mod:`mtvideo.pipeline.pose_sources`)
→ tracks (:mod:`mtvideo.tracking.registry`) → :class:`~mtvideo.pipeline.containers.Trajectories`
(:mod:`mtvideo.pipeline.localize`) → sinks (:mod:`mtvideo.pipeline.sinks`), committed together as
one output set (:mod:`mtvideo.pipeline.outputs`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mtvideo import __version__
from mtvideo.camera import SPREAD_KEYS, Camera
from mtvideo.errors import InputError
from mtvideo.pipeline.background import ReadAhead, quick_gil_handover
from mtvideo.pipeline.containers import Trajectories
from mtvideo.pipeline.history import TrackHistory
from mtvideo.pipeline.input_checks import check_name_length, check_poses_video, check_stem_clash
from mtvideo.pipeline.localize import GroundHistory, TrajectoryStage
from mtvideo.pipeline.outputs import OutputSet, all_output_paths, output_folder, output_paths
from mtvideo.pipeline.pose_sources import (
    EstimatorSource,
    PosesFileSource,
    PoseSource,
    file_backend,
)
from mtvideo.pipeline.settings import ProcessSettings
from mtvideo.pipeline.sinks import RunContext
from mtvideo.pipeline.stages import FrameStages
from mtvideo.tracking.offline import OfflineCompletion
from mtvideo.tracking.registry import OfflineTracker, check_tracker_name, create_tracker
from mtvideo.tracking.types import Poses
from mtvideo.video import VideoReader
from mtvideo.video.frame import Frame
from mtvideo.zones.ground import run_zones

log = logging.getLogger(__name__)

__all__ = ["Models", "ProcessResult", "output_paths", "process_video"]


@dataclass
class Models:
    """The networks, loaded once and reused for every video (per batch worker)."""

    mt: Any
    pose: Any | None  # PoseSelection, or None when poses come from a file
    mt_source: str = "shipped"
    #: the backend whose localizer ``mt`` has, and the checkpoint and device to load others
    mt_backend: str | None = None
    checkpoint: Path | None = None
    device: str = "cpu"
    _others: dict[str | None, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def load(cls, settings: ProcessSettings) -> Models:
        from mtvideo.model import load_model
        from mtvideo.pose.base import resolve_device

        pose = None
        if settings.pose.poses_file is None:
            from mtvideo.pose.select import select_estimator

            opts = {} if settings.pose.imgsz is None else {"imgsz": settings.pose.imgsz}
            opts["runtime"] = settings.pose.runtime
            pose = select_estimator(
                settings.pose.backend,
                device=settings.device,
                checkpoint=settings.pose.checkpoint,
                **opts,
            )
        # the localizer for the backend that makes (or made) the keypoints, loaded once
        poses_file = settings.pose.poses_file
        backend = pose.name if pose is not None else file_backend(poses_file)
        device = str(resolve_device(settings.device))
        mt = load_model(settings.model.checkpoint, device=device, backend=backend)
        source = "shipped" if settings.model.checkpoint is None else str(settings.model.checkpoint)
        return cls(mt, pose, source, backend, settings.model.checkpoint, device)

    def mt_for(self, backend: str | None) -> Any:
        """The model whose localizer was trained for ``backend``'s keypoints (the checkpoint's
        default one when it has none for it), loaded once: poses files may come from either."""
        if backend == self.mt_backend:
            return self.mt
        if backend not in self._others:
            from mtvideo.model import load_model

            self._others[backend] = load_model(self.checkpoint, self.device, backend=backend)
        return self._others[backend]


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


class AnalysisClock:
    """Which frames are analysed: a regular subset at about ``rate`` per second (all at 0 or at
    a rate at or above the video's)."""

    def __init__(self, fps: float, rate: float) -> None:
        self.every = rate <= 0 or rate >= fps * (1 - 1e-6)
        self.fps = fps if self.every else rate
        self._period = 1.0 / self.fps
        self._slack = 0.25 / fps  # timestamps jitter in variable-rate files
        self._next = -math.inf

    def take(self, time_s: float) -> bool:
        if self.every:
            return True
        if time_s + self._slack < self._next:
            return False
        if not math.isfinite(self._next):
            self._next = time_s
        while self._next <= time_s + self._slack:  # the next grid point after this frame
            self._next += self._period
        return True


@dataclass
class Counts:
    """Running counts for the summary."""

    frames: int = 0
    analysed: int = 0
    rows: int = 0
    rows_with_prediction: int = 0
    spans: dict[int, list[float]] = field(default_factory=dict)

    def add(self, traj: Trajectories | None) -> None:
        self.frames += 1
        if traj is None:
            return
        self.analysed += 1
        self.rows += len(traj)
        self.rows_with_prediction += int(traj.predicted.sum())
        for tid in traj.track_ids:
            self.spans.setdefault(int(tid), [traj.time_s, traj.time_s])[1] = traj.time_s


def pose_source(models: Models, settings: ProcessSettings, reader: VideoReader) -> PoseSource:
    """The backend, or the precomputed poses file (its keypoints checked against the image)."""
    pose = settings.pose
    if pose.poses_file is None:
        return EstimatorSource(models.pose, pose.keypoint_threshold)
    count = reader.info.frame_count
    return PosesFileSource(pose.poses_file, count, pose.keypoint_threshold, reader.size)


def choose_camera(
    settings: ProcessSettings,
    reader: VideoReader,
    source: PoseSource,
    clock: AnalysisClock,
    total: int,
    progress: Callable[[int, int], None] | None = None,
    stage: Callable[[str], None] | None = None,
) -> tuple[Camera, dict[str, Any], PoseSource]:
    """The camera file when given; else the camera estimated from the people (unless switched
    off), else the documented default. Returns the camera, what to add to its description and
    the pose source for the main pass (``stage("calibration")`` announces the
    self-calibration's pass, which ``progress`` then follows)."""
    size = reader.size
    cam = settings.camera
    if cam.ground_distance is not None and (cam.file is not None or not cam.self_calibration):
        raise InputError(
            "--ground-distance scales the self-calibration: not with --camera or "
            "--no-self-calibration"
        )
    if cam.file is not None:
        return Camera.from_file(cam.file, image_size=size), {}, source
    if cam.self_calibration:
        from mtvideo.pipeline.self_calibration import calibrated_camera

        window = VideoReader(
            reader.path, settings.fps, settings.start_s, settings.end_s, strict=reader.strict
        )
        window.warn_skipped = False  # the main pass warns once
        probe = AnalysisClock(reader.fps, settings.analysis_fps)
        analysed = total if clock.every else math.ceil(total * clock.fps / reader.fps)
        if stage is not None:
            stage("calibration")
        return calibrated_camera(settings, window, source, probe.take, analysed, progress)
    return Camera.default(size, cam.hfov_deg, cam.height_m), {}, source


def fusion_spread(camera: Camera) -> dict[str, Any]:
    """The estimated camera's spread that the ground fusion used (none for a measured one)."""
    spread = {k: camera.extra[k] for k in SPREAD_KEYS if k in camera.extra}
    return {"fusion_uncertainty": spread} if spread else {}


def build_stages(models, settings, source, camera, fps: float) -> FrameStages:
    """The per-frame chain for a video analysed at ``fps``."""
    tracker = create_tracker(settings.tracker.name, fps, **settings.tracker.kwargs())
    gap, forget = settings.model.history_max_gap_s, settings.model.history_forget_s
    mt = models.mt_for(getattr(source, "backend", None))
    steps, step_s = mt.obs_len, mt.step_s  # the checkpoint's time base
    history = TrackHistory(fps, gap, forget, steps, step_s)
    positions = GroundHistory(fps, gap, forget, steps, step_s)
    trajectories = TrajectoryStage(
        mt,
        camera,
        settings.model.ground_fusion,
        positions,
        settings.model.feet,
        settings.model.predictor,
    )
    offline = None
    if (settings.tracker.complete_tracks or settings.tracker.interpolate_gap_s > 0) and isinstance(
        tracker, OfflineTracker
    ):
        offline = OfflineCompletion(
            tracker,
            fps,
            tracker.min_hits,
            settings.tracker.complete_tracks,
            settings.tracker.interpolate_gap_s,
        )
    padding = settings.tracker.box_padding
    return FrameStages(source, tracker, history, trajectories, camera, offline, padding)


@dataclass
class Run:
    """Everything one run of :func:`process_video` set up, for its summary."""

    video: Path
    settings: ProcessSettings
    reader: VideoReader
    models: Models
    source: PoseSource
    camera: Camera
    camera_info: dict[str, Any]
    clock: AnalysisClock
    stages: FrameStages
    counts: Counts = field(default_factory=Counts)
    t_start: float = field(default_factory=time.perf_counter)


def process_video(
    video: str | Path,
    settings: ProcessSettings | None = None,
    models: Models | None = None,
    progress: Callable[[int, int], None] | None = None,
    force: bool = False,
    stage: Callable[[str], None] | None = None,
) -> ProcessResult:
    """Run the whole job on one video and write its outputs as one set (all or nothing).

    Args:
        video: the input file.
        settings: see :class:`ProcessSettings`.
        models: preloaded networks (batch runs reuse them); loaded from ``settings`` if None.
        progress: called as ``progress(frames_done, frames_total)`` after each frame of each
            pass: without a camera file the self-calibration's pass (every analysed frame through
            the pose network) comes first, then the main pass.
        force: use a poses file made from another video, and replace an output set that another
            input of the same stem wrote (:mod:`mtvideo.pipeline.input_checks`).
        stage: called with ``"calibration"`` before the self-calibration's pass and ``"main"``
            before the main pass, for a progress display.
    """
    settings, video, t_start = settings or ProcessSettings(), Path(video), time.perf_counter()
    reader = VideoReader(
        video, settings.fps, settings.start_s, settings.end_s, strict=settings.strict_decode
    )
    file_camera = None
    if settings.camera.file is not None:  # a bad camera file is refused before models load
        file_camera = Camera.from_file(settings.camera.file, image_size=reader.size)
    check_tracker_name(settings.tracker.name)  # and an unknown tracker
    check_inputs(video, settings, force)
    run_zones(settings.zones.file, file_camera, reader.size)  # and bad zones, where they can be
    outputs = OutputSet(video, settings)
    total = reader.expected_frames()
    if total == 0:
        raise InputError("no frames in the selected time window", video)
    models = models or Models.load(settings)
    source = pose_source(models, settings, reader)
    clock = AnalysisClock(reader.fps, settings.analysis_fps)
    camera, camera_info, source = choose_camera(
        settings, reader, source, clock, total, progress, stage
    )
    with contextlib.closing(source) if hasattr(source, "close") else contextlib.nullcontext():
        if stage is not None:
            stage("main")
        run = _run(video, settings, reader, models, source, camera, camera_info, clock, t_start)
        return _main_pass(run, outputs, progress, total)


def _run(video, settings, reader, models, source, camera, camera_info, clock, t_start) -> Run:
    """The main pass's stages on the chosen camera."""
    run_zones(settings.zones.file, camera, reader.size)  # pixel shapes on this camera's ground
    stages = build_stages(models, settings, source, camera, clock.fps)
    stages.times["pose"] += getattr(source, "pose_s", 0.0)  # the calibration pass's
    return Run(
        video, settings, reader, models, source, camera, camera_info, clock, stages, t_start=t_start
    )


def _main_pass(run: Run, outputs: OutputSet, progress, total: int) -> ProcessResult:
    """Track, localize and predict every frame, and write the outputs as one set."""
    video, settings, reader, stages, source = (
        run.video, run.settings, run.reader, run.stages, run.source
    )  # fmt: skip
    meta = {"mtvideo_version": __version__, "video": str(video)}
    ctx = RunContext(
        video, settings, run.camera, reader.size, reader.fps, stages.trajectories.pred_steps, meta
    )
    # decode and pose run in threads of their own, ahead of the tracker and the model
    with (
        quick_gil_handover(),
        ReadAhead(reader) as decode,
        ReadAhead(detected(decode, stages, run.clock), POSE_AHEAD, "pose") as people,
    ):
        # The pose backend's set-up and first frame hold the GIL most of the time (Ultralytics
        # builds, fuses and imports on its first call), so the outputs' imports (pandas, pyarrow,
        # matplotlib) start once its first frame is done: they then overlap the network's next
        # frames, which run mostly outside the GIL.
        people.wait_ready()
        with outputs.open(ctx):
            for decoded, (frame, poses) in enumerate(people, start=1):
                write(run, outputs, stages.push(frame, poses))
                if progress is not None:
                    progress(decoded, total)
            write(run, outputs, stages.flush())
            if run.counts.frames == 0:
                raise InputError("no frame could be decoded in the selected time window", video)
            stages.times["decode"] = decode.busy_s
            if hasattr(source, "warn_coverage"):
                source.warn_coverage()
            outputs.commit(lambda: summarise(run, outputs))
    s, c = outputs.summary, run.counts
    return ProcessResult(video, outputs.paths, c.frames, len(c.spans), c.rows, s["wall_time_s"], s)


def check_inputs(video: Path, settings: ProcessSettings, force: bool) -> None:
    """The checks of :mod:`mtvideo.pipeline.input_checks`, before any model loads."""
    check_name_length(video, output_folder(video, settings))
    check_stem_clash(video, all_output_paths(video, settings)["manifest"], force)
    if settings.pose.poses_file is not None:
        check_poses_video(settings.pose.poses_file, video, force)


#: frames the pose thread may run ahead of the tracker (each holds one decoded image)
POSE_AHEAD = 2


def detected(
    frames: Iterable[Frame], stages: FrameStages, clock: AnalysisClock
) -> Iterator[tuple[Frame, Poses | None]]:
    """Each decoded frame with its people (None for a frame that is not analysed). This is the
    pose stage; :func:`process_video` runs it in its own thread (the network releases the GIL),
    so on a machine with two cores the tracker and the model of one frame overlap the network
    on the next, and the frames leave in order as before."""
    for frame in frames:
        yield frame, stages.detect(frame, clock.take(frame.time_s))


def write(run: Run, outputs: OutputSet, released: list) -> None:
    """Hand the final frames to every sink, in order."""
    t0 = time.perf_counter()
    for frame, traj in released:
        outputs.write(frame, traj)
        run.counts.add(traj)
    run.stages.times["write"] += time.perf_counter() - t0


def summarise(run: Run, outputs: OutputSet) -> dict:
    """summary.json: input, resolved settings, pose, model, camera, counts, time per frame."""
    times = dict(run.stages.times)
    video_sink = outputs.sink("video")
    if video_sink is not None:
        times["render"] += video_sink.busy_s["render"]
        times["write"] += video_sink.busy_s["write"]
    counts, n = run.counts, run.counts.frames
    durations = [b - a for a, b in counts.spans.values()]
    elapsed = time.perf_counter() - run.t_start
    source, clock = run.source, run.clock
    return {
        "mtvideo_version": __version__,
        "command": sys.argv,
        "input": {
            **run.reader.info.as_dict(),
            "fps_used": run.reader.fps,
            "frames_undecodable": run.reader.skipped_frames,
        },
        "settings": run.settings.as_dict(),
        "pose": {**source.describe(), "model_keypoint_threshold": source.keypoint_threshold},
        "tracker": run.stages.tracker.describe(),
        "model": {
            "source": run.models.mt_source,
            **getattr(run.stages.trajectories.mt, "metadata", {}),
        },
        "camera": {**run.camera.describe(), **run.camera_info, **fusion_spread(run.camera)},
        "analysis": {"fps": clock.fps, "every_frame": clock.every, "frames": counts.analysed},
        "counts": {
            "frames": n,
            "rows": counts.rows,
            "tracks": len(counts.spans),
            "tracks_longer_than_3s": int(sum(d > 3.0 for d in durations)),
            "rows_with_prediction": counts.rows_with_prediction,
        },
        "time_per_frame_s": {k: v / n for k, v in times.items()},
        "wall_time_s": elapsed,
        "frames_per_s": n / elapsed if elapsed > 0 else math.nan,
    }
