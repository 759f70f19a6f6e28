"""The options of ``mtvideo process``, one spec per settings field, in --help order.

Each option's type and default come from its :class:`~mtvideo.pipeline.settings.ProcessSettings`
field and its bounds from that field's validation; this table adds the option's name where it
is not the field's, its help, and the conversion where the option is written differently (a
comma-separated ``--format``, repeated ``--tracker-option NAME=VALUE``).
"""

from __future__ import annotations

import json
from typing import Any

from mtvideo.errors import InputError


def tracker_options(items: list[str] | None) -> dict[str, Any]:
    """``NAME=VALUE`` strings → settings; values are read as JSON (numbers, true/false, null)
    and otherwise kept as text."""
    out: dict[str, Any] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--tracker-option takes NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = json.loads(text)
        except json.JSONDecodeError:
            out[name.strip()] = text
    return out


def _formats(text: str) -> tuple[str, ...]:
    return tuple(text.split(","))


#: option parameter name -> spec (see :func:`mtvideo.cli.dataclass_options.options_from`)
PROCESS_OPTIONS: dict[str, dict[str, Any]] = {
    "output": {
        "field": "output.dir",
        "decls": ("--output", "-o"),
        "help": "Output folder (default: beside input).",
    },
    "pose": {"field": "pose.backend", "help": "Pose backend: auto, openpifpaf or yolo."},
    "checkpoint": {
        "field": "pose.checkpoint",
        "help": "OpenPifpaf checkpoint name/path or YOLO weights path.",
    },
    "imgsz": {"field": "pose.imgsz", "help": "YOLO inference size."},
    "runtime": {
        "field": "pose.runtime",
        "help": (
            "YOLO network runtime: auto (default: OpenVINO where installed, on the CPU), "
            "torch, openvino or onnxruntime."
        ),
    },
    "poses": {
        "field": "pose.poses_file",
        "help": "Use precomputed poses (OpenPifpaf JSON / JSON lines).",
    },
    "camera": {"field": "camera.file", "help": "Camera JSON (K, dist, pose); see the README."},
    "hfov": {"field": "camera.hfov_deg", "help": "Horizontal FOV (deg) assumed without --camera."},
    "height": {"field": "camera.height_m", "help": "Camera height (m) assumed without --camera."},
    "fps": {"help": "Override the video's frame rate."},
    "start": {"field": "start_s", "help": "Start time (s)."},
    "end": {"field": "end_s", "help": "End time (s)."},
    "device": {"help": "cpu, cuda or auto."},
    "fmt": {
        "field": "output.formats",
        "type": str,
        "decls": ("--format",),
        "show": ",".join,
        "parse": _formats,
        "help": "Trajectory tables: csv, parquet or csv,parquet.",
    },
    "video": {
        "field": "output.video",
        "decls": ("--video/--no-video",),
        "help": "Annotated MP4.",
    },
    "keypoints": {
        "field": "output.keypoints",
        "decls": ("--keypoints",),
        "help": "Add the 51 keypoint columns to the CSV.",
    },
    "zones": {
        "field": "zones.file",
        "help": "Zones and counting lines (JSON, metres or pixels; docs/zones.md): writes "
        "crossings, zones and occupancy tables.",
    },
    "bin_s": {
        "field": "zones.bin_s",
        "decls": ("--bin-s",),
        "help": "Occupancy time bin with --zones (s).",
    },
    "report": {
        "field": "output.report",
        "decls": ("--report/--no-report",),
        "help": "Self-contained HTML report.",
    },
    "model": {
        "field": "model.checkpoint",
        "help": "MonoTransmotion checkpoint (default: shipped).",
    },
    "tracker": {
        "field": "tracker.name",
        "help": "Tracker by name: deepocsort, or one a package registers (entry point group "
        "mtvideo.trackers).",
    },
    "det_thresh": {"field": "tracker.det_thresh", "help": "Tracker detection-score threshold."},
    "appearance": {
        "field": "tracker.appearance",
        "help": "Tracker appearance cue (colour descriptor).",
    },
    "cmc": {"field": "tracker.cmc", "help": "Camera-motion compensation (moving cameras)."},
    "predictor": {
        "field": "model.predictor",
        "help": "Trajectory predictor: mt (the model), cv (constant velocity) or kalman.",
    },
    "ground_fusion": {
        "field": "model.ground_fusion",
        "help": "Place people where their feet are seen, fused with the model's position "
        "(needs a camera pose: a camera file or the self-calibration).",
    },
    "tracker_option": {
        "field": "tracker.options",
        "type": list[str] | None,
        "show": lambda options: None,
        "parse": tracker_options,
        "help": "A further tracker setting as NAME=VALUE, repeatable (e.g. max_age=40, "
        "min_hits=2, iou_threshold=0.25; see docs/tracking.md).",
    },
    "complete_tracks": {
        "field": "tracker.complete_tracks",
        "help": "Offline: output a confirmed track's frames from its birth, not its confirmation.",
    },
    "interpolate_gap": {
        "field": "tracker.interpolate_gap_s",
        "help": "Offline: bridge a track's gaps up to this long, in seconds (0: off).",
    },
    "self_calibration": {
        "field": "camera.self_calibration",
        "help": "Without --camera, estimate the camera from the people in the video "
        "(--no-self-calibration: the level default camera of --hfov and --height).",
    },
    "stature_m": {
        "field": "camera.stature_m",
        "help": "Mean stature of the people, for self-calibration (m).",
    },
    "ground_distance": {
        "field": "camera.ground_distance",
        "help": "U1,V1,U2,V2,METRES: two image points on the ground and their distance; "
        "fixes the scale of the self-calibration (its angles stay).",
    },
    "scene_lines": {
        "field": "camera.scene_lines",
        "help": "Self-calibration: also use the scene's vertical edges (walls, poles); "
        "--no-scene-lines: the people alone.",
    },
    "analysis_fps": {
        "help": "Analyse frames at about this rate (0: every frame); the MP4 keeps every frame.",
    },
    "kp_threshold": {
        "field": "pose.keypoint_threshold",
        "help": "Keypoint confidence the model needs (default: the pose backend's); a person "
        "with fewer than 7 keypoints over it keeps its 7 most confident.",
    },
    "strict_decode": {
        "decls": ("--strict-decode",),
        "help": "Stop at the first undecodable frame (default: skip such frames, with a warning).",
    },
}
