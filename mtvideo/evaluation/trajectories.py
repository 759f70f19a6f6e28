"""Score a ``<stem>.tracks.csv`` against 3D ground truth: detection, localization, uncertainty,
prediction and tracking, each on rows the tool actually wrote.

Conventions (docs/evaluation.md has the long form):

* frames: GT frame ``g`` (from 1) is clip frame ``g − 1 − start_frame``; GT times are clip frames
  over the run's fps, in the same time base as the CSV's ``time_s``;
* a tool row is a GT person when their boxes overlap at IoU ≥ 0.3 (Hungarian per frame);
* ``loc_sigma_m`` is read as the Laplace scale b of the ground position's error: the BEV error e
  is modelled as |Laplace(0, b)|, i.e. exponential with mean b, so half of the errors should lie
  within b·ln 2 ("coverage", 50 % when b is honest);
* prediction: the row's 6 predicted 0.5 s steps against the matched person's true position at
  ``time_s + 0.5·k`` (interpolated in GT time); constant velocity and the Kalman filter get the
  same track's own BEV positions sampled at 2 Hz ending at the row (as the pipeline samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from mtvideo.camera import Camera
from mtvideo.errors import InputError
from mtvideo.evaluation.gt3d import GroundTruth3D
from mtvideo.evaluation.matching import MATCH_IOU, match_frames
from mtvideo.evaluation.tracks_csv import ToolTracks
from mtvideo.model.baselines import KalmanPredictor, constant_velocity
from mtvideo.outputs import schema
from mtvideo.pipeline.history import OBS_STEPS, STEP_S, TrackHistory
from mtvideo.tracking.mot_io import MotRows

LN2 = math.log(2.0)
#: gaps between a track's rows that the 2 Hz sampling bridges (the pipeline's history rule)
MAX_GAP_S = TrackHistory(1.0).max_gap_s


@dataclass(frozen=True)
class Frames:
    """How the CSV's clip frames and times line up with the GT's frames."""

    start_frame: int
    fps: float
    first: int  # first clip frame the run covered
    last: int  # last clip frame the run covered

    def gt_to_clip(self, gt_frames: np.ndarray) -> np.ndarray:
        return gt_frames - 1 - self.start_frame

    def gt_time(self, gt_frames: np.ndarray) -> np.ndarray:
        return self.gt_to_clip(gt_frames) / self.fps


def resolve_frames(tracks: ToolTracks, start_frame: int, fps: float | None) -> Frames:
    """The fps (option, else the summary, else the CSV's own time_s/frame) and covered frames."""
    source = "--fps"
    if fps is None:
        fps, source = tracks.summary_fps(), "summary"
    if fps is None:
        f, t = tracks["frame"], tracks["time_s"]
        ok = (f > 0) & (t > 0)
        if not ok.any():
            raise InputError("cannot tell the frame rate from the CSV; pass --fps", tracks.path)
        fps, source = float(np.median(f[ok] / t[ok])), "csv"
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"the frame rate ({source}) must be > 0, got {fps}", tracks.path)
    n = tracks.summary_frames()
    if n is not None:
        start_s = ((tracks.summary or {}).get("settings") or {}).get("start_s") or 0.0
        first = round(float(start_s) * fps)
        last = first + n - 1
    else:
        first, last = 0, int(tracks.frames.max()) if len(tracks) else -1
    return Frames(int(start_frame), float(fps), first, last)


def analysed_frames(tracks: ToolTracks, frames: Frames) -> np.ndarray | None:
    """The clip frames a run with ``--analysis-fps`` analysed (None: every frame), recomputed
    with the pipeline's own rule from the summary's rate; exact for constant-rate videos."""
    from mtvideo.pipeline.process import AnalysisClock

    analysis = (tracks.summary or {}).get("analysis") or {}
    if not analysis or analysis.get("every_frame", True):
        return None
    clock = AnalysisClock(frames.fps, float(analysis["fps"]))
    clip = np.arange(frames.first, frames.last + 1)
    return clip[[clock.take((f - frames.first) / frames.fps) for f in clip]]


def to_self_frame(
    camera: Camera, xy_world: np.ndarray, axis_px: tuple[float, float] | None = None
) -> np.ndarray:
    """World XY → the camera-centred frame of a self-calibrated run (origin at the camera's foot
    point, Y along the optical axis, or the ray through ``axis_px``, projected on the ground, X
    to the right)."""
    from mtvideo.calibration.geometry import to_self_frame as shared

    if np.linalg.norm(np.asarray(camera.R_world_from_cam)[:2, 2]) < 1e-9:
        raise InputError("the true camera looks straight down: no ground direction for Y")
    return np.asarray(shared(camera, xy_world, axis_px))


def same_pose(a: Camera, b: Camera) -> bool:
    return bool(
        np.allclose(a.R_world_from_cam, b.R_world_from_cam, atol=1e-4)
        and np.allclose(a.center_world, b.center_world, atol=1e-3)
    )


def sample_track(times: np.ndarray, xy: np.ndarray, t: float, fps: float) -> np.ndarray | None:
    """A track's position at time ``t`` by the pipeline's 2 Hz sampling rule: the nearest row
    within half a frame period, else linear interpolation between rows at most ``MAX_GAP_S``
    apart (see :class:`mtvideo.pipeline.history.TrackHistory`)."""
    j = int(np.searchsorted(times, t))
    cands = [c for c in (j - 1, j) if 0 <= c < len(times)]
    if not cands:
        return None
    best = min(cands, key=lambda c: abs(times[c] - t))
    if abs(times[best] - t) <= 0.5 / fps + 1e-6:
        return xy[best]
    if 0 < j < len(times) and times[j] - times[j - 1] <= MAX_GAP_S:
        w = (t - times[j - 1]) / (times[j] - times[j - 1])
        return xy[j - 1] * (1 - w) + xy[j] * w
    return None


def own_history(tracks: ToolTracks, fps: float) -> np.ndarray:
    """(K, 4, 2) each row's track's own BEV positions at t − 1.5, t − 1, t − 0.5, t (NaN when a
    step cannot be sampled)."""
    out = np.full((len(tracks), OBS_STEPS, 2), np.nan)
    bev, times, ids = tracks.bev, tracks["time_s"], tracks.ids
    for tid in np.unique(ids):
        rows = np.flatnonzero((ids == tid) & np.isfinite(bev).all(1))
        rows = rows[np.argsort(times[rows], kind="stable")]
        t, xy = times[rows], bev[rows]
        for r in rows:
            for k in range(OBS_STEPS):
                p = sample_track(t, xy, times[r] - STEP_S * (OBS_STEPS - 1 - k), fps)
                if p is None:
                    break
                out[r, k] = p
    return out


def true_future(gt: GroundTruth3D, frames: Frames, pid: int, t: float) -> np.ndarray | None:
    """(6, 2) the person's true positions at ``t + 0.5·k`` (k = 1..6), interpolated in GT time;
    None when the future leaves the person's annotated span."""
    g_frames, g_xy = gt.person(pid)
    gt_t = frames.gt_time(g_frames)
    want = t + schema.PRED_DT_S * np.arange(1, schema.PRED_STEPS + 1)
    if want[-1] > gt_t[-1] + 1e-6 or want[0] < gt_t[0] - 1e-6:
        return None
    return np.stack([np.interp(want, gt_t, g_xy[:, i]) for i in (0, 1)], axis=-1)


def _stats(e: np.ndarray) -> dict:
    e = e[np.isfinite(e)]
    if not e.size:
        return {"median": math.nan, "mean": math.nan, "p90": math.nan, "n": 0}
    return {
        "median": float(np.median(e)),
        "mean": float(np.mean(e)),
        "p90": float(np.percentile(e, 90)),
        "n": int(e.size),
    }


def _rule_predictions(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constant velocity and the Kalman baseline on (N, 4, 2) world tracks (relative inside)."""
    if not len(obs):
        empty = np.zeros((0, schema.PRED_STEPS, 2))
        return empty, empty
    anchor = obs[:, -1:]
    rel = torch.as_tensor(obs - anchor, dtype=torch.float64)
    with torch.no_grad():
        cv = constant_velocity(rel, schema.PRED_STEPS).numpy() + anchor
        kf = KalmanPredictor()(rel).numpy() + anchor
    return cv, kf


def _ade_fde(pred: np.ndarray, truth: np.ndarray) -> dict:
    if not len(pred):
        return {"ade_m": math.nan, "fde_m": math.nan}
    err = np.linalg.norm(pred - truth, axis=-1)
    return {"ade_m": float(err.mean()), "fde_m": float(err[:, -1].mean())}


def evaluate_trajectories(
    tracks: ToolTracks,
    gt: GroundTruth3D,
    start_frame: int = 0,
    fps: float | None = None,
    camera_truth: Camera | None = None,
    tracking: bool = True,
    predictors: dict | None = None,
) -> dict:
    """Every number of ``mtvideo evaluate-trajectories`` as one JSON-friendly dict.

    ``predictors`` maps extra names to functions (N, 4, 2) own history → (N, 6, 2), scored on the
    same rows as constant velocity and Kalman (e.g. the shipped model's ``predict``)."""
    frames = resolve_frames(tracks, start_frame, fps)
    tool_cam, true_cam, self_frame, warning = _cameras(tracks, camera_truth)
    gt, analysed = _gt_of_the_run(tracks, gt, frames)
    # the run's Y axis is its camera's ray through its own principal point (the image centre for
    # a self-calibrated camera), which the true camera places in the world
    axis_px = (float(tool_cam.K[0, 2]), float(tool_cam.K[1, 2])) if self_frame else None
    gt_xy_tool = to_self_frame(camera_truth, gt.xy, axis_px) if self_frame else gt.xy
    gt_boxes = gt.boxes.copy()
    gt_boxes[:, 2:] += gt_boxes[:, :2]
    tool_gt_frames = tracks.frames + 1 + frames.start_frame
    match = match_frames(tool_gt_frames, tracks.boxes_xyxy, gt.frames, gt_boxes, MATCH_IOU)
    m = match >= 0
    out: dict = {
        "tracks": str(tracks.path),
        "frames": {
            "fps": frames.fps,
            "start_frame": frames.start_frame,
            "clip_frames": [frames.first, frames.last],
            "gt_rows": len(gt),
            "analysed_frames_only": analysed is not None,
            "gt_people": len(np.unique(gt.ids)),
            "tool_rows": len(tracks),
        },
        "bev_frame": (
            "camera-centred (GT moved by the true pose, Y along its ray through the run's "
            "principal point)"
            if self_frame
            else "GT world"
        ),
        "warning": warning,
        "match_iou": MATCH_IOU,
        "matched_rows": int(m.sum()),
        "recall": float(m.sum() / len(gt)),
        "precision": float(m.sum() / len(tracks)) if len(tracks) else math.nan,
    }
    bev = tracks.bev
    err = np.full(len(tracks), np.nan)
    err[m] = np.linalg.norm(bev[m] - gt_xy_tool[match[m]], axis=1)
    out["bev_error_m"] = _stats(err[m])
    out["bev_error_optical_axis_m"] = None
    if self_frame:  # the same with Y along the true optical axis instead
        gt_axis = to_self_frame(camera_truth, gt.xy)
        out["bev_error_optical_axis_m"] = _stats(np.linalg.norm(bev[m] - gt_axis[match[m]], axis=1))
    dist_err = np.full(len(tracks), np.nan)
    out["distance_error"] = None
    if tool_cam is not None and true_cam is not None:
        out["distance_error"] = _distance_error(bev, gt, match, tool_cam, true_cam, dist_err)
    out["coverage"] = _coverage(err, dist_err, tracks["loc_sigma_m"], m)
    gt_tool = GroundTruth3D(gt.frames, gt.ids, gt.boxes, gt_xy_tool)
    out["prediction"] = _prediction(tracks, gt_tool, frames, match, predictors or {})
    if tracking:
        out["tracking"] = _tracking(tracks, gt, tool_gt_frames)
    return out


def _cameras(tracks: ToolTracks, camera_truth: Camera | None):
    """The run's camera, the true one, whether the run's BEV is in a frame of its own (its
    camera is not the true pose), and the warning when nothing says where the truth is."""
    tool_cam = tracks.summary_camera()
    true_cam = camera_truth if camera_truth is not None else tool_cam
    if tool_cam is None:
        tool_cam = camera_truth
    self_frame = bool(
        camera_truth is not None and tool_cam is not None and not same_pose(tool_cam, camera_truth)
    )
    warning = None
    if (
        camera_truth is None
        and tool_cam is not None
        and (not tool_cam.pose_known or "self" in tool_cam.source.lower())
    ):
        warning = (
            f"the run's camera ({tool_cam.source}) is not a calibration: its BEV is camera-centred "
            "while the ground truth is in its own world frame; pass --camera-truth CAM.json"
        )
    return tool_cam, true_cam, self_frame, warning


def _gt_of_the_run(tracks: ToolTracks, gt: GroundTruth3D, frames: Frames):
    """The ground truth of the frames the run covered (and analysed), in the tool's frame
    numbering, and the analysed frames (None: every frame)."""
    clip = frames.gt_to_clip(gt.frames)
    keep = (clip >= frames.first) & (clip <= frames.last)
    analysed = analysed_frames(tracks, frames)
    if analysed is not None:  # --analysis-fps: only the analysed frames have rows
        keep &= np.isin(clip, analysed)
    if not keep.any():
        raise InputError(
            f"no ground-truth frame falls in the run's clip frames {frames.first}..{frames.last} "
            f"(GT frame = clip frame + 1 + start frame {frames.start_frame}); check --start-frame"
        )
    return GroundTruth3D(gt.frames[keep], gt.ids[keep], gt.boxes[keep], gt.xy[keep]), analysed


def _distance_error(bev, gt, match, tool_cam: Camera, true_cam: Camera, dist_err) -> dict:
    """Camera-to-person distance error of the matched rows (each camera its own distance);
    fills ``dist_err`` (signed, per tool row) for the coverage."""
    m = match >= 0
    d_tool = np.linalg.norm(np.c_[bev, np.zeros(len(bev))] - tool_cam.center_world, axis=1)
    gxyz = np.c_[gt.xy, np.zeros(len(gt))]
    d_true = np.linalg.norm(gxyz - true_cam.center_world, axis=1)
    dist_err[m] = d_tool[m] - d_true[match[m]]
    rel = np.abs(dist_err[m]) / d_true[match[m]]
    ok = np.isfinite(dist_err[m])
    return {
        "median_abs_m": float(np.median(np.abs(dist_err[m][ok]))) if ok.any() else math.nan,
        "median_rel_pct": float(100 * np.median(rel[ok])) if ok.any() else math.nan,
        "median_signed_m": float(np.median(dist_err[m][ok])) if ok.any() else math.nan,
        "n": int(ok.sum()),
    }


def _coverage(err, dist_err, sigma, m) -> dict:
    """How often the errors lie within b·ln 2 (0.5 when the Laplace scale b is honest)."""
    ok = m & np.isfinite(err) & np.isfinite(sigma) & (sigma > 0)
    return {
        "definition": "share of matched rows with BEV error <= ln(2) * loc_sigma_m "
        "(loc_sigma_m = Laplace scale b; 0.5 when honest)",
        "bev": float(np.mean(err[ok] <= LN2 * sigma[ok])) if ok.any() else math.nan,
        "distance": (
            float(np.mean(np.abs(dist_err[ok]) <= LN2 * sigma[ok])) if ok.any() else math.nan
        ),
        "median_error_over_b": float(np.median(err[ok] / sigma[ok])) if ok.any() else math.nan,
        "n": int(ok.sum()),
    }


def _tracking(tracks: ToolTracks, gt: GroundTruth3D, tool_gt_frames: np.ndarray) -> dict:
    """HOTA, IDF1, MOTA and friends of the run's tracks against the ground truth's boxes."""
    from mtvideo.tracking.metrics import evaluate as track_metrics

    boxes = tracks.boxes_xyxy.copy()
    boxes[:, 2:] -= boxes[:, :2]
    order = np.argsort(tool_gt_frames, kind="stable")
    rows = MotRows(tool_gt_frames[order], tracks.ids[order], boxes[order], np.ones(len(order)))
    s = track_metrics(gt.as_mot(), rows, tracks.path)
    return {
        "HOTA": s.hota,
        "IDF1": s.idf1,
        "MOTA": s.mota,
        "IDSW": s.id_switches,
        "DetA": s.deta,
        "AssA": s.assa,
    }


def _prediction(
    tracks: ToolTracks, gt: GroundTruth3D, frames: Frames, match: np.ndarray, extra: dict
) -> dict:
    """ADE/FDE of the tool, constant velocity and Kalman on the same rows (see module doc)."""
    pred = tracks.predictions()
    hist = own_history(tracks, frames.fps)
    times = tracks["time_s"]
    rows, futures = [], []
    for r in np.flatnonzero((match >= 0) & (tracks["predicted"] == 1)):
        if not (np.isfinite(pred[r]).all() and np.isfinite(hist[r]).all()):
            continue
        fut = true_future(gt, frames, int(gt.ids[match[r]]), float(times[r]))
        if fut is None:
            continue
        rows.append(r)
        futures.append(fut)
    idx = np.asarray(rows, np.int64)
    truth = np.stack(futures) if futures else np.zeros((0, schema.PRED_STEPS, 2))
    cv, kf = _rule_predictions(hist[idx])
    n_pred = int(((match >= 0) & (tracks["predicted"] == 1)).sum())
    out = {
        "rows": len(idx),
        "matched_rows_with_prediction": n_pred,
        "tool": _ade_fde(pred[idx], truth),
        "cv": _ade_fde(cv, truth),
        "kalman": _ade_fde(kf, truth),
    }
    for name, fn in extra.items():
        own = np.asarray(fn(hist[idx]), np.float64) if len(idx) else truth
        out[name] = _ade_fde(own, truth)
    return out
