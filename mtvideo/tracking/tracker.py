"""Deep OC-SORT: OC-SORT (OCM, ORU, OCR) plus camera-motion compensation, dynamic appearance
and adaptive weighting. With the three additions off it behaves as the official OC-SORT.
"""

from __future__ import annotations

import logging

import numpy as np

from mtvideo.tracking.appearance import AppearanceModel, make_appearance_model
from mtvideo.tracking.association import associate_by_iou, associate_first, direction_score
from mtvideo.tracking.boxes import iou_matrix
from mtvideo.tracking.cmc import SparseFlowCMC
from mtvideo.tracking.config import TrackerConfig
from mtvideo.tracking.track import Track
from mtvideo.tracking.types import Tracks

log = logging.getLogger(__name__)


def _check_inputs(
    boxes: np.ndarray, scores: np.ndarray, keypoints: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    b = np.asarray(boxes, dtype=np.float64)
    if b.size == 0:
        b = b.reshape(0, 4)
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"boxes must have shape (N, 4) x1, y1, x2, y2, got {b.shape}")
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if s.shape != (len(b),):
        raise ValueError(f"scores must have shape ({len(b)},), got {s.shape}")
    if not (np.isfinite(b).all() and np.isfinite(s).all()):
        raise ValueError("boxes and scores must be finite")
    k = None
    if keypoints is not None:
        k = np.asarray(keypoints, dtype=np.float64)
        if k.shape != (len(b), 17, 3):
            raise ValueError(f"keypoints must have shape ({len(b)}, 17, 3), got {k.shape}")
    return b, s, k


def appearance_alpha(scores: np.ndarray, det_thresh: float, alpha_fixed: float) -> np.ndarray:
    """Dynamic appearance: the EMA factor of each detection's embedding.

    ``trust = (score − det_thresh) / (1 − det_thresh)`` and ``α = α_f + (1 − α_f)(1 − trust)``:
    α = 1 (the track's embedding is kept) at ``score = det_thresh`` and α = α_f at score 1.
    """
    trust = (np.asarray(scores, dtype=np.float64) - det_thresh) / (1.0 - det_thresh)
    return alpha_fixed + (1.0 - alpha_fixed) * (1.0 - trust)


class DeepOCSort:
    """Online multi-person tracker. Call :meth:`update` once per frame, in order.

    Args:
        config: settings (default :class:`TrackerConfig`: Deep OC-SORT's official ones, with
            appearance and CMC on; both act only on the frames given to :meth:`update`).
        fps: frame rate, used to express ``max_age_s`` in frames.
        appearance_model: overrides the model built from ``config`` (anything with
            ``__call__(frame_rgb, boxes, keypoints) -> (N, D)`` unit vectors).
    """

    def __init__(
        self,
        config: TrackerConfig | None = None,
        fps: float = 25.0,
        appearance_model: AppearanceModel | None = None,
    ) -> None:
        self.config = config or TrackerConfig()
        self.fps = float(fps)
        self.max_age = self.config.max_age_frames(self.fps)
        self.tracks: list[Track] = []
        self.frame_count = 0
        self._next_uid = 0
        self._next_public_id = 1
        self._appearance: AppearanceModel | None = None
        if self.config.appearance:
            self._appearance = appearance_model or make_appearance_model(self.config.reid_model)
        self._cmc = (
            SparseFlowCMC(self.config.cmc_downscale, self.config.cmc_min_inliers)
            if self.config.cmc
            else None
        )
        self.last_affine = np.eye(2, 3)
        self.matches: list[tuple[int, int | None, int]] = []

    def update(
        self,
        boxes_xyxy: np.ndarray,
        scores: np.ndarray,
        frame_rgb: np.ndarray | None = None,
        keypoints: np.ndarray | None = None,
    ) -> Tracks:
        """Track one frame's detections.

        Args:
            boxes_xyxy: (N, 4) boxes x1, y1, x2, y2 in pixels (N may be 0).
            scores: (N,) detection scores; only those above ``det_thresh`` are used.
            frame_rgb: (H, W, 3) uint8 RGB frame, needed for appearance and CMC.
            keypoints: (N, 17, 3) x, y, confidence, anchors the colour descriptor.

        Returns:
            The confirmed tracks matched in this frame (see :class:`Tracks`).
        """
        cfg = self.config
        boxes, scores, keypoints = _check_inputs(boxes_xyxy, scores, keypoints)
        self.frame_count += 1
        keep = np.flatnonzero(scores > cfg.det_thresh)
        det_boxes = boxes[keep]
        det_scores = scores[keep]
        det_kps = keypoints[keep] if keypoints is not None else None

        det_embs: np.ndarray | None = None
        if self._appearance is not None and frame_rgb is not None and len(keep):
            det_embs = self._appearance(frame_rgb, det_boxes, det_kps)

        if self._cmc is not None and frame_rgb is not None:
            # mask every detection, low-score ones too: people move on their own
            self.last_affine = self._cmc.estimate(frame_rgb, boxes)
            if not np.allclose(self.last_affine, np.eye(2, 3)):
                for trk in self.tracks:
                    trk.warp(self.last_affine)

        predicted = np.array([trk.predict() for trk in self.tracks]).reshape(-1, 4)
        finite = np.isfinite(predicted).all(axis=1)
        if not finite.all():
            self.tracks = [t for t, ok in zip(self.tracks, finite, strict=True) if ok]
            predicted = predicted[finite]

        unmatched_dets, unmatched_trks = self._associate(det_boxes, det_scores, det_embs, predicted)
        for trk_i in unmatched_trks:
            self.tracks[trk_i].mark_missed()
        for det_i in unmatched_dets:
            emb = None if det_embs is None else det_embs[det_i]
            trk = Track(det_boxes[det_i], int(det_i), self._next_uid, cfg.delta_t, emb, cfg.oru)
            trk.score = float(det_scores[det_i])
            self.tracks.append(trk)
            self._next_uid += 1
        out = self._output(det_boxes, keep)
        #: every track matched (or born) in this frame, confirmed or not, as (internal id,
        #: public id or None, index of its detection among the inputs): what an offline pass
        #: needs to output a confirmed track's earlier frames (:mod:`mtvideo.tracking.offline`)
        self.matches = [
            (trk.uid, trk.public_id, int(keep[trk.det_index]))
            for trk in self.tracks
            if trk.time_since_update == 0
        ]
        return out

    def _associate(
        self,
        det_boxes: np.ndarray,
        det_scores: np.ndarray,
        det_embs: np.ndarray | None,
        predicted: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        alphas = appearance_alpha(det_scores, cfg.det_thresh, cfg.alpha_fixed_emb)
        n_trk = len(self.tracks)
        if n_trk == 0:
            return np.arange(len(det_boxes)), np.zeros(0, np.int64)

        velocities = np.zeros((n_trk, 2))
        previous = np.zeros((n_trk, 4))
        previous_valid = np.zeros(n_trk, bool)
        last_boxes = np.zeros((n_trk, 4))
        has_last = np.zeros(n_trk, bool)
        for j, trk in enumerate(self.tracks):
            if trk.velocity is not None:
                velocities[j] = trk.velocity
            prev = trk.previous_observation()
            if prev is not None:
                previous[j] = prev
                previous_valid[j] = True
                last_boxes[j] = trk.last_observation
                has_last[j] = True

        emb_cost = None
        if det_embs is not None:
            trk_embs = [trk.embedding for trk in self.tracks]
            if all(e is not None for e in trk_embs):
                emb_cost = det_embs @ np.stack(trk_embs).T

        iou = iou_matrix(det_boxes, predicted)
        direction = direction_score(
            det_boxes, det_scores, previous, previous_valid, velocities, cfg.inertia
        )
        first = associate_first(
            iou,
            direction,
            emb_cost,
            cfg.iou_threshold,
            cfg.w_association_emb,
            cfg.adaptive_weighting,
            cfg.aw_param,
        )
        for d, t in first.matches:
            self._match(self.tracks[t], d, det_boxes, det_scores, det_embs, alphas)
        unmatched_dets, unmatched_trks = first.unmatched_dets, first.unmatched_tracks

        # OCR: unmatched detections against the unmatched tracks' last observations.
        if cfg.ocr and len(unmatched_dets) and len(unmatched_trks):
            iou_left = iou_matrix(det_boxes[unmatched_dets], last_boxes[unmatched_trks])
            iou_left[:, ~has_last[unmatched_trks]] = 0.0
            if iou_left.max() > cfg.iou_threshold:
                second = associate_by_iou(iou_left, cfg.iou_threshold)
                for d_sub, t_sub in second.matches:
                    d, t = unmatched_dets[d_sub], unmatched_trks[t_sub]
                    self._match(self.tracks[t], d, det_boxes, det_scores, det_embs, alphas)
                unmatched_dets = np.setdiff1d(unmatched_dets, unmatched_dets[second.matches[:, 0]])
                unmatched_trks = np.setdiff1d(unmatched_trks, unmatched_trks[second.matches[:, 1]])
        return unmatched_dets, unmatched_trks

    def _match(
        self,
        trk: Track,
        d: int,
        det_boxes: np.ndarray,
        det_scores: np.ndarray,
        det_embs: np.ndarray | None,
        alphas: np.ndarray,
    ) -> None:
        trk.update(det_boxes[d], det_scores[d], int(d))
        if det_embs is not None:
            trk.update_embedding(det_embs[d], float(alphas[d]))

    def _output(self, det_boxes: np.ndarray, keep: np.ndarray) -> Tracks:
        cfg = self.config
        ids, boxes, scores, det_index = [], [], [], []
        alive: list[Track] = []
        for trk in self.tracks:
            if trk.time_since_update < 1 and (
                trk.hit_streak >= cfg.min_hits or self.frame_count <= cfg.min_hits
            ):
                if trk.public_id is None:
                    trk.public_id = self._next_public_id
                    self._next_public_id += 1
                ids.append(trk.public_id)
                boxes.append(det_boxes[trk.det_index])
                scores.append(trk.score)
                det_index.append(int(keep[trk.det_index]))
            if trk.time_since_update <= self.max_age:
                alive.append(trk)
        self.tracks = alive
        if not ids:
            return Tracks.empty()
        order = np.argsort(ids, kind="stable")
        return Tracks(
            np.asarray(ids)[order],
            np.asarray(boxes)[order],
            np.asarray(scores)[order],
            np.asarray(det_index)[order],
        )
