"""The annotated video: skeletons, IDs and distances, predicted paths on the ground, a BEV inset.

Drawing is OpenCV only (headless), on a copy of the frame. The BEV panel's static part (grid,
camera, field of view) is drawn once and reused.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from itertools import pairwise

import cv2
import numpy as np

from mtvideo.camera import Camera
from mtvideo.outputs.bev import ViewExtent, grid_step, view_extent
from mtvideo.outputs.colors import track_color
from mtvideo.pose.types import Keypoint

_K = Keypoint
#: the COCO skeleton's edges
SKELETON = (
    (_K.LEFT_ANKLE, _K.LEFT_KNEE),
    (_K.LEFT_KNEE, _K.LEFT_HIP),
    (_K.RIGHT_ANKLE, _K.RIGHT_KNEE),
    (_K.RIGHT_KNEE, _K.RIGHT_HIP),
    (_K.LEFT_HIP, _K.RIGHT_HIP),
    (_K.LEFT_SHOULDER, _K.LEFT_HIP),
    (_K.RIGHT_SHOULDER, _K.RIGHT_HIP),
    (_K.LEFT_SHOULDER, _K.RIGHT_SHOULDER),
    (_K.LEFT_SHOULDER, _K.LEFT_ELBOW),
    (_K.RIGHT_SHOULDER, _K.RIGHT_ELBOW),
    (_K.LEFT_ELBOW, _K.LEFT_WRIST),
    (_K.RIGHT_ELBOW, _K.RIGHT_WRIST),
    (_K.LEFT_EYE, _K.RIGHT_EYE),
    (_K.NOSE, _K.LEFT_EYE),
    (_K.NOSE, _K.RIGHT_EYE),
    (_K.LEFT_EYE, _K.LEFT_EAR),
    (_K.RIGHT_EYE, _K.RIGHT_EAR),
    (_K.LEFT_EAR, _K.LEFT_SHOULDER),
    (_K.RIGHT_EAR, _K.RIGHT_SHOULDER),
)


def _pt(xy: np.ndarray) -> tuple[int, int]:
    return int(np.rint(xy[0])), int(np.rint(xy[1]))


@dataclass(frozen=True)
class TrackDrawing:
    """What the renderer needs of one track in one frame."""

    track_id: int
    box: np.ndarray  # (4,) x1, y1, x2, y2
    keypoints: np.ndarray  # (17, 3)
    distance_m: float
    bev_xy: np.ndarray  # (2,) world metres, NaN if unknown
    pred_xy: np.ndarray | None  # (6, 2) world metres


class FrameAnnotator:
    """Draws one frame's tracks; keeps the short BEV history of every track for the inset.

    Args:
        camera: the camera model (predicted paths are drawn into the image only when its pose
            is known, i.e. from a camera file).
        image_size: (width, height) of the frames.
        history_s: how much past path the BEV inset shows.
        fps: frame rate (turns ``history_s`` into a number of frames).
        kp_threshold: keypoints below this confidence are not drawn.
    """

    def __init__(
        self,
        camera: Camera,
        image_size: tuple[int, int],
        fps: float,
        history_s: float = 6.0,
        kp_threshold: float = 0.2,
        inset_fraction: float = 0.32,
    ) -> None:
        self.camera = camera
        self.w, self.h = image_size
        self.kp_threshold = kp_threshold
        self.extent: ViewExtent = view_extent(camera, image_size)
        self.panel = max(120, int(min(self.w, self.h) * inset_fraction) // 2 * 2)
        self._history: dict[int, deque] = {}
        self._history_len = max(2, int(history_s * fps))
        self._background = self._draw_background()
        self._line = max(1, round(min(self.w, self.h) / 400))
        self._font = max(0.35, min(self.w, self.h) / 1400)

    # -- BEV panel ---------------------------------------------------------------------------

    def _to_panel(self, xy: np.ndarray) -> np.ndarray:
        e = self.extent
        s = self.panel - 1
        u = (xy[..., 0] - e.xmin) / (e.xmax - e.xmin) * s
        v = (e.ymax - xy[..., 1]) / (e.ymax - e.ymin) * s
        return np.stack([u, v], axis=-1)

    def _draw_background(self) -> np.ndarray:
        e = self.extent
        img = np.full((self.panel, self.panel, 3), 24, np.uint8)
        step = grid_step(e.xmax - e.xmin)
        for x in np.arange(np.ceil(e.xmin / step) * step, e.xmax, step):
            u = int(np.rint(self._to_panel(np.array([x, e.ymin]))[0]))
            cv2.line(img, (u, 0), (u, self.panel - 1), (60, 60, 60), 1)
        for y in np.arange(np.ceil(e.ymin / step) * step, e.ymax, step):
            v = int(np.rint(self._to_panel(np.array([e.xmin, y]))[1]))
            cv2.line(img, (0, v), (self.panel - 1, v), (60, 60, 60), 1)
        fov = self._to_panel(e.fov_polygon).round().astype(np.int32)
        overlay = img.copy()
        cv2.fillPoly(overlay, [fov], (70, 70, 40))
        img = cv2.addWeighted(overlay, 0.5, img, 0.5, 0)
        cv2.polylines(img, [fov], True, (150, 150, 90), 1, cv2.LINE_AA)
        cam = tuple(self._to_panel(e.camera_xy).round().astype(int))
        for corner in self._to_panel(e.far_corners).round().astype(int):
            cv2.line(img, cam, tuple(corner), (110, 110, 70), 1, cv2.LINE_AA)
        cv2.circle(img, cam, 4, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.putText(
            img,
            f"grid {step:g} m",
            (4, self.panel - 6),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.35,
            (170, 170, 170),
            1,
            cv2.LINE_AA,
        )
        cv2.rectangle(img, (0, 0), (self.panel - 1, self.panel - 1), (200, 200, 200), 1)
        return img

    def _draw_panel(self, tracks: list[TrackDrawing]) -> np.ndarray:
        img = self._background.copy()
        for trk in tracks:
            color = track_color(trk.track_id)
            past = self._history.get(trk.track_id)
            if past and len(past) > 1:
                pts = self._to_panel(np.asarray(past)).round().astype(np.int32)
                cv2.polylines(img, [pts], False, color, 1, cv2.LINE_AA)
            if np.all(np.isfinite(trk.bev_xy)):
                p = tuple(self._to_panel(trk.bev_xy).round().astype(int))
                cv2.circle(img, p, 3, color, -1, cv2.LINE_AA)
                if trk.pred_xy is not None:
                    path = np.vstack([trk.bev_xy, trk.pred_xy])
                    pts = self._to_panel(path).round().astype(np.int32)
                    for a, b in pairwise(pts):
                        cv2.line(img, tuple(a), tuple(b), color, 1, cv2.LINE_AA)
                    for q in pts[1:]:
                        cv2.circle(img, tuple(q), 1, color, -1)
        return img

    # -- the frame ---------------------------------------------------------------------------

    def draw(self, image: np.ndarray, tracks: list[TrackDrawing]) -> np.ndarray:
        """Return an annotated copy of ``image`` (H, W, 3 RGB)."""
        out = image.copy()
        for trk in tracks:
            if np.all(np.isfinite(trk.bev_xy)):
                hist = self._history.setdefault(trk.track_id, deque(maxlen=self._history_len))
                hist.append(np.asarray(trk.bev_xy, dtype=float))
        for trk in tracks:
            self._draw_track(out, trk)
        panel = self._draw_panel(tracks)
        x0 = self.w - self.panel - 8
        if x0 >= 0 and self.panel + 8 <= self.h:
            out[8 : 8 + self.panel, x0 : x0 + self.panel] = panel
        return out

    def _draw_track(self, img: np.ndarray, trk: TrackDrawing) -> None:
        color = track_color(trk.track_id)
        kps = trk.keypoints
        ok = kps[:, 2] >= self.kp_threshold
        for a, b in SKELETON:
            if ok[a] and ok[b]:
                cv2.line(img, _pt(kps[a]), _pt(kps[b]), color, self._line + 1, cv2.LINE_AA)
        for k in np.flatnonzero(ok):
            cv2.circle(img, _pt(kps[k]), self._line + 1, color, -1, cv2.LINE_AA)
        if trk.pred_xy is not None and self.camera.pose_known and np.all(np.isfinite(trk.bev_xy)):
            path = np.vstack([trk.bev_xy, trk.pred_xy])
            ground = np.c_[path, np.zeros(len(path))]
            uv, front = self.camera.project(ground)
            inside = front & (np.abs(uv) < 4 * max(self.w, self.h)).all(axis=1)
            pts = uv[inside].round().astype(np.int32)
            if len(pts) > 1:
                cv2.polylines(img, [pts], False, color, self._line + 1, cv2.LINE_AA)
                for q in pts[1:]:
                    cv2.circle(img, tuple(q), self._line + 2, color, 1, cv2.LINE_AA)
        x1, y1 = int(trk.box[0]), int(trk.box[1])
        label = f"{trk.track_id}"
        if np.isfinite(trk.distance_m):
            label += f" {trk.distance_m:.1f}m"
        (tw, th), base = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, self._font, 1)
        y_text = max(th + 2, y1 - 3)
        cv2.rectangle(img, (x1, y_text - th - 2), (x1 + tw + 2, y_text + base - 1), color, -1)
        dark = sum(color) > 380
        cv2.putText(
            img,
            label,
            (x1 + 1, y_text - 1),
            cv2.FONT_HERSHEY_SIMPLEX,
            self._font,
            (0, 0, 0) if dark else (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
