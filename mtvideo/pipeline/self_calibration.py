"""The camera of a run without a camera file: estimated from the people in the video itself.

Before the main pass, the pose source runs on every frame the run will analyse; their people are
fed to an :class:`~mtvideo.calibration.observation_stream.ObservationStream` as they come (bounded
memory, however long the video), and :func:`self_calibrate` turns them into a camera. The people
are kept on disk (:mod:`mtvideo.pipeline.pose_spill`) and handed back to the main pass, so no frame
goes through the pose network twice. When the people do not allow an estimate (too few, a
near-level camera), the run falls back to the documented default camera with one warning.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from mtvideo.camera import Camera, estimate_spread
from mtvideo.pipeline.background import ReadAhead, quick_gil_handover
from mtvideo.pipeline.pose_sources import PoseSource
from mtvideo.pipeline.pose_spill import PoseSpill, SpilledPoses
from mtvideo.pipeline.settings import ProcessSettings
from mtvideo.pose.types import Person
from mtvideo.video import VideoReader

if TYPE_CHECKING:  # imported when the pass runs: SciPy comes with it
    from mtvideo.calibration.observation_stream import ObservationStream

log = logging.getLogger(__name__)

#: decoded frames (and their people) each thread of the calibration pass holds ready
DECODE_AHEAD = 2


def import_calibration() -> None:
    """Import the fit's modules (SciPy's solvers among them, about a second)."""
    import mtvideo.calibration.selfcal  # noqa: F401


@dataclass
class Gathered:
    """What the calibration pass collected: the people's observations, the spilled people, and
    what it cost."""

    stream: ObservationStream
    spill: PoseSpill
    pose_s: float  # the pose source's time (the main pass's, done early)
    stream_cpu_s: float  # turning the people into observations (the fit's)


def gather_people(
    reader: VideoReader,
    source: PoseSource,
    take: Callable[[float], bool],
    progress: Callable[[int, int], None] | None = None,
    total: int = 0,
    meanwhile: Callable[[], None] | None = None,
    backdrop=None,
) -> Gathered:
    """Run the pose source on every analysed frame (``take(time_s)`` says which), feed their
    people to an observation stream, and spill them for the main pass; every analysed frame is
    offered to ``backdrop`` (a :class:`~mtvideo.calibration.scene_lines.Backdrop`, for the
    scene-lines cue).

    Decode and the pose network run in threads of their own, as in the main pass, so the next
    frame decodes while the network runs, and ``meanwhile()`` (the fit's imports) and the stream
    run on this thread while the network, which releases the GIL, works through the frames.
    """
    pose_s = 0.0

    def posed(frames) -> Iterator[tuple[int, float, list[Person] | None, Any]]:
        nonlocal pose_s
        for frame in frames:
            if not take(frame.time_s):
                yield frame.index, frame.time_s, None, None
                continue
            t0 = time.perf_counter()
            people = source(frame)
            pose_s += time.perf_counter() - t0
            yield frame.index, frame.time_s, people, frame.image if backdrop else None

    from mtvideo.calibration.observation_stream import ObservationStream

    stream, spill, cpu_s = ObservationStream(), PoseSpill(), 0.0
    try:
        with (
            quick_gil_handover(),  # the network needs the GIL back between operators
            ReadAhead(reader, DECODE_AHEAD, "calibration-decode") as frames,
            ReadAhead(posed(frames), DECODE_AHEAD, "calibration-pose") as people,
        ):
            if meanwhile is not None:
                meanwhile()
            for done, (index, time_s, found, image) in enumerate(people, start=1):
                if found is not None:
                    t0 = time.thread_time()
                    if backdrop is not None:
                        backdrop.offer(spill.frames, image)
                    stream.add(time_s, found)
                    cpu_s += time.thread_time() - t0
                    spill.write(index, found)
                if progress is not None:
                    progress(done, total)
    except BaseException:
        spill.close()
        raise
    return Gathered(stream, spill, pose_s, cpu_s)


def camera_with_spread(result, size: tuple[int, int]) -> Camera:
    """The self-calibrated camera, carrying its spread (``extra``) for the ground fusion."""
    camera = result.camera(size)
    est, std = result.estimate, result.spread
    camera.extra.update(
        estimate_spread(
            std.get("pitch_deg"),
            float(est["height_m"]),
            std.get("height_m"),
            float(est["focal_px"]),
            std.get("focal_px"),
        )
    )
    return camera


def calibrated_camera(
    settings: ProcessSettings,
    reader: VideoReader,
    source: PoseSource,
    take: Callable[[float], bool],
    analysed: int,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[Camera, dict[str, Any], SpilledPoses]:
    """The self-calibrated camera (or the default), its description, and the pose source for the
    main pass (answering from the calibration pass's people). ``analysed``: about how many frames
    the run analyses (for the scene-lines cue's spread of frames)."""
    size = reader.size
    gd = None
    if settings.camera.ground_distance is not None:
        from mtvideo.calibration.ground_distance import check_inside, parse_ground_distance

        gd = parse_ground_distance(settings.camera.ground_distance)
        check_inside(gd, size)
    backdrop = None
    if settings.camera.scene_lines:
        from mtvideo.calibration.scene_lines import Backdrop

        backdrop = Backdrop(analysed)
    total = reader.expected_frames()
    got = gather_people(reader, source, take, progress, total, import_calibration, backdrop)
    spilled = SpilledPoses(source, got.spill, got.pose_s)
    try:
        from mtvideo.calibration import self_calibrate

        cpu0 = time.process_time()
        lines = backdrop.segments() if backdrop is not None else None
        result = self_calibrate(
            got.stream, size, stature_m=settings.camera.stature_m, ground_distance=gd, lines=lines
        )
    except BaseException:
        spilled.close()
        raise
    # the fit's own CPU time, and the stream's (the poses are the main pass's, done early)
    cpu_s = round(time.process_time() - cpu0 + got.stream_cpu_s, 3)
    info = {"self_calibration": {**result.describe(), "cpu_s": cpu_s}}
    if result.ok:
        return camera_with_spread(result, size), info, spilled
    log.warning(  # named: in a batch the workers' warnings interleave
        "%s: self-calibration: %s; using the default camera (level, %g° field of view, %g m "
        "high)%s",
        reader.path.name,
        result.reason,
        settings.camera.hfov_deg,
        settings.camera.height_m,
        "" if gd is None else "; --ground-distance not used",
    )
    return Camera.default(size, settings.camera.hfov_deg, settings.camera.height_m), info, spilled
