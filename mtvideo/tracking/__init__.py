"""The tracking stage: Deep OC-SORT (OC-SORT + CMC + dynamic appearance + adaptive weighting).

    from mtvideo.tracking import DeepOCSort, TrackerConfig, detections_from_people

    tracker = DeepOCSort(TrackerConfig(), fps=7.0)
    boxes, scores, keypoints = detections_from_people(people)
    tracks = tracker.update(boxes, scores, frame_rgb, keypoints)   # -> Tracks
    tracks.ids, tracks.boxes, tracks.scores, tracks.det_index

With ``appearance``, ``cmc`` and ``adaptive_weighting`` off it behaves as the official OC-SORT.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mtvideo.lazy import lazy_getattr

if TYPE_CHECKING:
    from mtvideo.tracking.appearance import ColourDescriptor, TorchScriptReID
    from mtvideo.tracking.config import TrackerConfig
    from mtvideo.tracking.poses import boxes_from_keypoints, detections_from_people
    from mtvideo.tracking.run import track_detections, track_file
    from mtvideo.tracking.tracker import DeepOCSort
    from mtvideo.tracking.types import Tracks

#: imported on first use: the CLI reads TrackerConfig without loading OpenCV or PyAV
_WHERE = {
    "ColourDescriptor": "appearance",
    "TorchScriptReID": "appearance",
    "TrackerConfig": "config",
    "boxes_from_keypoints": "poses",
    "detections_from_people": "poses",
    "track_detections": "run",
    "track_file": "run",
    "DeepOCSort": "tracker",
    "Tracks": "types",
}
__all__ = [
    "ColourDescriptor",
    "DeepOCSort",
    "TorchScriptReID",
    "TrackerConfig",
    "Tracks",
    "boxes_from_keypoints",
    "detections_from_people",
    "track_detections",
    "track_file",
]


__getattr__ = lazy_getattr(__name__, _WHERE)
