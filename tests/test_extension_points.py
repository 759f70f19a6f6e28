"""Adding an output format, a tracker or a pose backend is one class plus one entry point.

Each toy below is declared the way docs/architecture.md says, as an entry point of a package
installed on a temporary ``sys.path`` (a ``.dist-info`` folder, as pip writes it); then
``mtvideo process`` runs on the real example clip and the toy's effect shows in the outputs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.io_utils import temp_beside
from mtvideo.pipeline.sinks import SinkSpec, sink_specs
from mtvideo.pose.base import PoseEstimator, register_backend
from mtvideo.pose.types import Person
from mtvideo.tracking.boxes import iou_matrix
from mtvideo.tracking.types import Tracks

runner = CliRunner()


# -- a toy output format: one line per analysed frame
class FrameCountSink:
    def __init__(self, path: Path, ctx) -> None:
        self.path = path
        self.temp_path = temp_beside(path, ".txt")
        self._lines: list[str] = []

    def write(self, frame, trajectories) -> None:
        if trajectories is not None:
            self._lines.append(f"{frame.index},{len(trajectories)}")

    def finish(self, record) -> None:
        self.temp_path.write_text("\n".join(self._lines) + "\n")

    def commit(self) -> None:
        self.temp_path.replace(self.path)

    def abort(self) -> None:
        self.temp_path.unlink(missing_ok=True)


def open_frame_counts(path: Path, ctx) -> FrameCountSink:
    return FrameCountSink(path, ctx)


FRAME_COUNTS = SinkSpec("frame_counts", ".frames.txt", f"{__name__}:open_frame_counts")


# -- a toy tracker: greedy IoU matching, no motion model
class IouTracker:
    needs_image = False

    def __init__(self, fps: float, **settings) -> None:
        self.det_thresh = settings.get("det_thresh", 0.3)
        self._boxes = np.zeros((0, 4))
        self._ids = np.zeros(0, np.int64)
        self._next = 1

    def update(self, poses, image) -> Tracks:
        keep = np.flatnonzero(poses.scores > self.det_thresh)
        boxes = poses.boxes[keep]
        ids = np.zeros(len(boxes), np.int64)
        if len(self._boxes) and len(boxes):
            iou = iou_matrix(boxes, self._boxes)
            for i in np.argsort(-iou.max(axis=1)):
                j = int(np.argmax(iou[i]))
                if iou[i, j] >= 0.3 and self._ids[j] not in ids:
                    ids[i] = self._ids[j]
        for i in np.flatnonzero(ids == 0):
            ids[i], self._next = self._next, self._next + 1
        self._boxes, self._ids = boxes, ids
        return Tracks(ids, boxes, poses.scores[keep], keep)

    def describe(self) -> dict:
        return {"name": "iou"}


# -- a toy pose backend: one standing person, always at the same place
class StandingPersonEstimator(PoseEstimator):
    name = "standing"
    model_keypoint_threshold = 0.3

    def __init__(self, device: str = "auto", **options) -> None:
        self.device = device

    def __call__(self, frame_rgb: np.ndarray) -> list[Person]:
        # a 90 px tall person whose feet stand at (400, 400): COCO keypoints top to bottom
        ys = np.array(
            [310, 307, 307, 309, 309, 330, 330, 355, 355, 375, 375, 360, 360, 380, 380, 400, 400],
            float,
        )
        xs = np.array(
            [400, 398, 402, 395, 405, 390, 410, 386, 414, 385, 415, 393, 407, 393, 407, 393, 407],
            float,
        )
        kps = np.stack([xs, ys, np.full(17, 0.9)], axis=1)
        return [Person(keypoints=kps, bbox=np.array([383.0, 305, 417, 402]), score=0.9)]


ENTRY_POINTS = f"""\
[mtvideo.trackers]
iou = {__name__}:IouTracker

[mtvideo.pose_backends]
standing = {__name__}:StandingPersonEstimator

[mtvideo.sinks]
frame_counts = {__name__}:FRAME_COUNTS
"""


@pytest.fixture()
def registered(tmp_path, monkeypatch):
    """The toys as the entry points of an installed package ``mtvideo-toys``."""
    info = tmp_path / "site" / "mtvideo_toys-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mtvideo-toys\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))


def test_nothing_is_found_without_the_package():
    from mtvideo.tracking.registry import tracker_targets

    assert "iou" not in tracker_targets()
    assert "frame_counts" not in {s.key for s in sink_specs()}


def test_toy_sink_tracker_and_pose_backend(tmp_path, registered, example_clip, example_camera):
    out = tmp_path / "out"
    args = [
        "process",
        str(example_clip),
        "--camera",
        str(example_camera),
        "--end",
        "2",
        "--pose",
        "standing",
        "--no-video",
        "--output",
        str(out),
    ]
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    rows = pd.read_csv(out / "campus_walk.tracks.csv")
    # the toy backend's one person in each of the 14 frames before 2 s, tracked by Deep OC-SORT
    assert set(rows["track_id"]) == {1} and rows["frame"].max() == 13
    counts = (out / "campus_walk.frames.txt").read_text().split()
    assert len(counts) == 14  # one line per analysed frame, written with the rest of the set
    summary = json.loads((out / "campus_walk.summary.json").read_text())
    assert summary["outputs"]["frame_counts"] == "campus_walk.frames.txt"
    assert summary["pose"]["backend"] == "standing"
    assert summary["pose"]["model_keypoint_threshold"] == 0.3

    # the IoU tracker by --tracker: one track, one row in every frame, no offline completion
    iou_out = tmp_path / "iou"
    args[-1] = str(iou_out)
    result = runner.invoke(app, [*args, "--tracker", "iou"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    summary = json.loads((iou_out / "campus_walk.summary.json").read_text())
    assert summary["tracker"] == {"name": "iou"}
    rows = pd.read_csv(iou_out / "campus_walk.tracks.csv")
    assert len(rows) == 14 and set(rows["track_id"]) == {1}


def test_an_unknown_tracker_is_one_line_before_any_frame(tmp_path, example_clip, example_camera):
    args = ["process", str(example_clip), "--camera", str(example_camera), "--tracker", "nope"]
    result = runner.invoke(app, [*args, "--output", str(tmp_path)])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "error: --tracker: unknown tracker 'nope'; choose one of: deepocsort"
    ]
    assert not list(tmp_path.iterdir())


def test_backend_without_threshold_is_refused():
    class Vague(PoseEstimator):
        name = "vague"

        def __call__(self, frame_rgb):
            return []

    import sys

    sys.modules[__name__].Vague = Vague
    register_backend("vague", f"{__name__}:Vague")
    from mtvideo.pose.base import backend_class

    with pytest.raises(TypeError, match="model_keypoint_threshold"):
        backend_class("vague")


def test_the_offline_completion_takes_a_tracker_that_reports_its_matches():
    """Deep OC-SORT names ``matches`` and ``min_hits`` (``OfflineTracker``) and gets the offline
    completion; the toy IoU tracker is a plain ``Tracker`` and its frames go straight through."""
    from mtvideo.tracking.registry import DeepOCSortTracker, OfflineTracker, Tracker

    deep = DeepOCSortTracker(7.0, appearance=False, cmc=False, min_hits=2)
    assert isinstance(deep, OfflineTracker) and deep.min_hits == 2
    toy = IouTracker(7.0)
    assert isinstance(toy, Tracker) and not isinstance(toy, OfflineTracker)
