"""The pipeline's background threads (decode read-ahead, render write-behind): an error in either
reaches the main loop as itself, the main loop's own error stops both, and no thread is left."""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Iterator

import pytest

from mtvideo.pipeline.background import ReadAhead, WriteBehind


@pytest.fixture
def no_thread_left():
    """Fails the test if a thread it started is still alive 2 s after it ends."""
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    left = [t for t in threading.enumerate() if t not in before]
    while left and time.monotonic() < deadline:
        time.sleep(0.01)
        left = [t for t in left if t.is_alive()]
    assert not left, [t.name for t in left]


def csv_only(tmp_path, poses, camera, **options):
    """A run on precomputed poses with a camera file that writes only the CSV (and the summary)."""
    from mtvideo.pipeline import ProcessSettings
    from mtvideo.pipeline.settings import CameraSettings, OutputSettings, PoseSettings

    return ProcessSettings(
        output=OutputSettings(dir=tmp_path / "out", video=False, formats=("csv",)),
        pose=PoseSettings(poses_file=poses),
        camera=CameraSettings(file=camera),
        **options,
    )


def failing_source(n_good: int, error: BaseException) -> Iterator[int]:
    yield from range(n_good)
    raise error


@pytest.mark.parametrize("n_good", [0, 3, 20])
def test_read_ahead_hands_the_decoder_error_to_the_consumer(no_thread_left, n_good):
    error = ValueError(f"corrupt packet after frame {n_good}")
    decode = ReadAhead(failing_source(n_good, error), depth=4)
    got = []
    with pytest.raises(ValueError) as info:
        for item in decode:
            got.append(item)
    assert info.value is error  # the very exception, not a wrapper: same type, message, traceback
    assert got == list(range(n_good))  # nothing before the failure is lost
    assert any(c.co_name == "failing_source" for c in _frames(info.value))  # where it arose


def test_read_ahead_error_opening_the_source(no_thread_left):
    class Unopenable:
        def __iter__(self):
            raise FileNotFoundError(2, "No such file or directory", "clip.mp4")

    with pytest.raises(FileNotFoundError, match=r"clip\.mp4"):
        list(ReadAhead(Unopenable()))


def test_read_ahead_stops_when_the_main_loop_fails(no_thread_left):
    produced = itertools.count()
    decode = ReadAhead((next(produced) for _ in itertools.count()), depth=2)  # never ends
    with pytest.raises(RuntimeError, match="model failed"):
        try:
            for item in decode:
                if item == 5:
                    raise RuntimeError("model failed")
        except BaseException:
            decode.close()
            raise
    made = next(produced)
    time.sleep(0.3)
    assert next(produced) == made + 1  # the decoder pulls no more frames after close
    assert made <= 5 + 2 + 2  # at most the queue's depth ahead (plus the one in hand)


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()])
@pytest.mark.parametrize("fail_at", [0, 3, 39])
def test_write_behind_hands_the_writer_error_to_the_caller(no_thread_left, error, fail_at):
    done = []

    def work(item: int) -> None:
        if item == fail_at:
            raise error
        done.append(item)

    render = WriteBehind(work, depth=2)
    with pytest.raises(type(error)) as info:
        try:
            for i in range(40):
                render.submit(i)
                time.sleep(0.001)
            render.finish()
        except BaseException:
            render.close()  # as process_video does
            raise
    assert info.value is error
    assert done == list(range(fail_at))  # in order, and nothing written after the failure


def test_write_behind_finish_raises_an_error_on_the_last_item(no_thread_left):
    def work(item: int) -> None:
        if item == 2:
            raise ValueError("encoder rejected frame 2")

    render = WriteBehind(work)
    for i in range(3):
        render.submit(i)
    with pytest.raises(ValueError, match="encoder rejected frame 2"):
        render.finish()


def test_write_behind_stops_without_the_rest_when_the_main_loop_fails(no_thread_left):
    done = []

    def slow(item: int) -> None:
        time.sleep(0.1)
        done.append(item)

    render = WriteBehind(slow, depth=8)
    for i in range(9):  # 0.9 s of work queued
        render.submit(i)
    t0 = time.perf_counter()
    render.close()
    assert time.perf_counter() - t0 < 0.5  # the item in hand finishes, the queue is dropped
    assert len(done) <= 2


def test_main_loop_error_stops_both_threads(no_thread_left):
    """The shape of ``process_video``: frames read ahead, drawings written behind, and the
    per-frame work failing at frame 5."""
    written = []
    decode = ReadAhead(iter(range(10_000)), depth=8)
    render = WriteBehind(lambda item: (time.sleep(0.01), written.append(item)), depth=8)
    with pytest.raises(RuntimeError, match="frame 5"):
        try:
            for frame in decode:
                if frame == 5:
                    raise RuntimeError("tracker failed at frame 5")
                render.submit(frame)
            render.finish()
        except BaseException:
            decode.close()
            render.close()
            raise
    assert written == list(range(len(written))) and len(written) <= 5


def _frames(exc: BaseException):
    tb = exc.__traceback__
    while tb is not None:
        yield tb.tb_frame.f_code
        tb = tb.tb_next


def test_pose_runs_ahead_of_the_tracker_in_its_own_thread(
    no_thread_left, monkeypatch, tmp_path, short_poses, example_camera, example_clip
):
    """``process_video`` runs the pose stage in a thread of its own: while the tracker works on
    frame k (in the calling thread), the poses of frame k + 1 are being found; the frames still
    reach the tracker in order. Serially, the tracker of frame k would wait for that in vain."""
    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.pose_sources import PosesFileSource
    from mtvideo.tracking.registry import DeepOCSortTracker

    started: dict[int, threading.Event] = {}
    pose_threads, track_threads, posed, tracked, overlapped = set(), set(), [], [], []
    find, track = PosesFileSource.__call__, DeepOCSortTracker.update

    def pose(self, frame):
        pose_threads.add(threading.current_thread())
        posed.append(frame.index)
        started.setdefault(frame.index, threading.Event()).set()
        return find(self, frame)

    def update(self, poses, image):
        track_threads.add(threading.current_thread())
        index = len(tracked)  # every frame is analysed: the k-th update is frame k
        tracked.append(index)
        if index + 1 < n_frames and all(overlapped):  # after one miss, fail without waiting
            nxt = started.setdefault(index + 1, threading.Event())
            overlapped.append(nxt.wait(timeout=3.0))
        return track(self, poses, image)

    monkeypatch.setattr(PosesFileSource, "__call__", pose)
    monkeypatch.setattr(DeepOCSortTracker, "update", update)
    settings = csv_only(tmp_path, short_poses, example_camera, end_s=1.5, analysis_fps=0)
    from mtvideo.video import VideoReader

    n_frames = VideoReader(example_clip, end_s=1.5).expected_frames()
    result = process_video(example_clip, settings)
    assert result.frames == n_frames > 3
    assert posed == list(range(n_frames)) and len(tracked) == n_frames
    assert all(overlapped) and len(overlapped) == n_frames - 1
    assert track_threads == {threading.main_thread()}
    assert threading.main_thread() not in pose_threads and len(pose_threads) == 1


def test_threads_hand_the_gil_over_quickly_during_a_run_only(
    no_thread_left, monkeypatch, tmp_path, short_poses, example_camera, example_clip
):
    """While ``process_video``'s threads run, the interpreter's switch interval is the short one
    (the pose network waits less for the GIL between its operators); afterwards the caller's own
    setting is back, also when the run fails."""
    import sys

    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.background import SWITCH_INTERVAL_S
    from mtvideo.tracking.registry import DeepOCSortTracker

    seen: list[float] = []
    track = DeepOCSortTracker.update

    def update(self, poses, image):
        seen.append(sys.getswitchinterval())
        return track(self, poses, image)

    monkeypatch.setattr(DeepOCSortTracker, "update", update)
    settings = csv_only(tmp_path, short_poses, example_camera, end_s=1.0)
    before = sys.getswitchinterval()
    mine = before * 2
    sys.setswitchinterval(mine)
    try:
        process_video(example_clip, settings)
        assert seen and all(s == pytest.approx(SWITCH_INTERVAL_S) for s in seen)
        assert sys.getswitchinterval() == pytest.approx(mine)

        def broken(self, poses, image):
            raise RuntimeError("tracker broke")

        monkeypatch.setattr(DeepOCSortTracker, "update", broken)
        with pytest.raises(RuntimeError, match="tracker broke"):
            process_video(example_clip, settings)
        assert sys.getswitchinterval() == pytest.approx(mine)
    finally:
        sys.setswitchinterval(before)


def test_read_ahead_wait_ready_waits_for_the_first_item_without_taking_it(no_thread_left):
    """``wait_ready`` returns once the first item is queued (or the source ended or failed), and
    the consumer still gets every item."""
    gate = threading.Event()

    def gated() -> Iterator[int]:
        gate.wait(5)
        yield from range(3)

    with ReadAhead(gated(), depth=2) as items:
        assert not items.wait_ready(timeout=0.2)
        gate.set()
        assert items.wait_ready(timeout=5)
        assert list(items) == [0, 1, 2]
    with ReadAhead(iter(()), depth=2) as empty:
        assert empty.wait_ready(timeout=5)
        assert list(empty) == []
    with ReadAhead(failing_source(0, OSError("unreadable")), depth=2) as broken:
        assert broken.wait_ready(timeout=5)
        with pytest.raises(OSError, match="unreadable"):
            list(broken)


def test_outputs_open_after_the_first_frame_has_its_poses(
    no_thread_left, monkeypatch, tmp_path, short_poses, example_camera, example_clip
):
    """The outputs (whose imports hold the GIL) open only once the pose stage has finished the
    first frame, whose set-up holds it too; every frame still reaches every output."""
    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.outputs import OutputSet
    from mtvideo.pipeline.pose_sources import PosesFileSource

    posed: list[int] = []
    at_open: list[list[int]] = []
    find, open_outputs = PosesFileSource.__call__, OutputSet.open

    def pose(self, frame):
        if frame.index == 0:  # a slow first call, like a network's set-up
            time.sleep(0.5)
        people = find(self, frame)
        posed.append(frame.index)
        return people

    def opened(self, ctx):
        at_open.append(list(posed))
        return open_outputs(self, ctx)

    monkeypatch.setattr(PosesFileSource, "__call__", pose)
    monkeypatch.setattr(OutputSet, "open", opened)
    settings = csv_only(tmp_path, short_poses, example_camera, end_s=1.0, analysis_fps=0)
    result = process_video(example_clip, settings)
    assert len(at_open) == 1 and at_open[0][:1] == [0]
    assert result.frames == len(posed) > 3


def test_without_a_camera_file_every_analysed_frame_is_posed_once(
    no_thread_left, monkeypatch, tmp_path, short_poses, example_clip
):
    """The self-calibration's pass runs the pose source on every analysed frame (every other
    one here) and the main pass answers from what it kept: each frame is posed once, in order,
    and the progress display hears of both passes."""
    from mtvideo.pipeline import process_video
    from mtvideo.pipeline.pose_sources import PosesFileSource

    posed: list[int] = []
    find = PosesFileSource.__call__

    def pose(self, frame):
        posed.append(frame.index)
        return find(self, frame)

    monkeypatch.setattr(PosesFileSource, "__call__", pose)
    settings = csv_only(tmp_path, short_poses, None, end_s=3.0, analysis_fps=3.5)
    stages, done = [], []
    result = process_video(
        example_clip, settings, progress=lambda d, t: done.append((d, t)), stage=stages.append
    )
    analysed = result.summary["analysis"]["frames"]
    assert posed == list(range(0, 2 * analysed - 1, 2)) and analysed >= 10
    assert result.summary["camera"]["self_calibration"]["n_frames"] == analysed
    assert stages == ["calibration", "main"]
    total = result.frames
    ends = [i for i, (d, t) in enumerate(done) if d == t == total]
    assert len(ends) == 2 and ends[0] == total - 1  # to the end in the first pass, then the second
    assert result.summary["time_per_frame_s"]["pose"] > 0  # the first pass's pose time counts
