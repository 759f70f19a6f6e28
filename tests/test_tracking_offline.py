"""Offline track completion: a confirmed track's first frames and short gaps are output too.

Synthetic walkers show exactly which rows appear; the real TUD detections show what it is worth.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from mtvideo.tracking.offline import OfflineCompletion
from mtvideo.tracking.registry import create_tracker
from mtvideo.tracking.types import Poses

FPS = 10.0


class _Frame:
    def __init__(self, index: int) -> None:
        self.index = index
        self.time_s = index / FPS


def _walker(frame: int) -> np.ndarray:
    """A 40×100 px box moving 4 px a frame to the right."""
    x = 100.0 + 4 * frame
    return np.array([x, 200.0, x + 40, 300.0])


def _poses(boxes: list[np.ndarray]) -> Poses:
    n = len(boxes)
    kps = np.zeros((n, 17, 3))
    for i, b in enumerate(boxes):
        kps[i, :, 0] = b[0] + 20
        kps[i, :, 1] = np.linspace(b[1], b[3], 17)
        kps[i, :, 2] = 0.9
    return Poses(np.array(boxes).reshape(-1, 4), np.full(n, 0.9), kps)


def _run(present, complete: bool, max_gap_s: float, frames: int = 40):
    tracker = create_tracker("deepocsort", FPS, appearance=False, cmc=False)
    offline = OfflineCompletion(tracker, FPS, 3, complete, max_gap_s)
    released = []
    for f in range(frames):
        boxes = [_walker(f)] if present(f) else []
        released += offline.push(_Frame(f), _poses(boxes), None)
    released += offline.flush()
    assert [r.frame.index for r in released] == list(range(frames))  # every frame, in order
    return {r.frame.index: r for r in released}


def test_a_confirmed_track_is_output_from_its_birth():
    out = _run(lambda f: f >= 10, complete=True, max_gap_s=0.0)
    assert [f for f, r in out.items() if len(r.ids)] == list(range(10, 40))
    assert np.allclose(out[10].boxes[0], _walker(10))
    late = _run(lambda f: f >= 10, complete=False, max_gap_s=0.0)
    # without completion: from the online tracker's first output of it on (its confirmation)
    tracker = create_tracker("deepocsort", FPS, appearance=False, cmc=False)
    online = [
        f for f in range(40) if len(tracker.update(_poses([_walker(f)] if f >= 10 else []), None))
    ]
    assert online[0] > 10
    assert [f for f, r in late.items() if len(r.ids)] == online


def test_short_gaps_are_interpolated_long_ones_not():
    gap = set(range(20, 24))  # 0.4 s without a detection
    out = _run(lambda f: f not in gap, complete=True, max_gap_s=1.0)
    for f in gap:
        r = out[f]
        assert list(r.ids) == [1]
        np.testing.assert_allclose(r.boxes[0], _walker(f), atol=1e-9)  # linear motion
        assert math.isnan(r.scores[0])  # an interpolated row has no detection score
        assert r.keypoints[0, :, 2].min() > 0
    too_long = _run(lambda f: f not in gap, complete=True, max_gap_s=0.3)
    assert all(len(too_long[f].ids) == 0 for f in gap)
    assert list(too_long[24].ids) == [1]  # the same track after the gap


def test_frames_that_are_not_analysed_pass_through_in_order():
    tracker = create_tracker("deepocsort", FPS, appearance=False, cmc=False)
    offline = OfflineCompletion(tracker, FPS, 3, True, 1.0)
    released = []
    for f in range(30):
        poses = _poses([_walker(f)]) if f % 3 == 0 else None  # every third frame analysed
        released += offline.push(_Frame(f), poses, None)
    released += offline.flush()
    assert [r.frame.index for r in released] == list(range(30))
    assert [r.analysed for r in released] == [f % 3 == 0 for f in range(30)]


def _benchmark():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "offline_tracking.py"
    spec = importlib.util.spec_from_file_location("offline_tracking", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("sequence", ["TUD-Campus", "TUD-Stadtmitte"])
def test_completion_helps_on_real_detections(shared_data, sequence):
    """Official OC-SORT settings on the real TUD detections: the online output still scores the
    official code's numbers; completion and interpolation each raise HOTA and MOTA."""
    from mtvideo.tracking.metrics import evaluate
    from mtvideo.tracking.mot_io import read_mot

    bench = _benchmark()
    gt = read_mot(shared_data / "mot" / sequence / "gt.txt", "ground-truth", ordered=False)
    scores = {name: evaluate(gt, bench.run(sequence, v)) for name, v in bench.VARIANTS.items()}
    official = {"TUD-Campus": 49.89, "TUD-Stadtmitte": 51.60}[sequence]
    assert scores["online"].hota == pytest.approx(official, abs=0.01)
    both = scores["complete + interpolate 1 s"]
    for part in ("complete only", "interpolate 1 s only"):
        assert scores[part].hota > scores["online"].hota + 0.5
        assert scores[part].mota > scores["online"].mota + 1.0
    assert both.hota > scores["online"].hota + 2.0
