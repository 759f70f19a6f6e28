"""Poses as OpenPifpaf-style JSON: read precomputed poses, write this stage's output.

One person is OpenPifpaf's ``Annotation.json_data()`` dict::

    {"keypoints": [x0, y0, c0, x1, y1, c1, ...],   # 17 × (x, y, confidence), COCO order
     "bbox": [x, y, w, h], "score": 0.87, "category_id": 1}

Files that are read:

* one frame as a JSON list of such dicts (``python -m openpifpaf.predict --json-output``);
* JSON lines, one frame per line, either ``{"frame": i, "predictions": [...]}`` (as written by
  ``python -m openpifpaf.video --json-output``, whose frame numbers start at 1) or a bare list.
  Our own files add ``"time_s"`` and number frames from 0, like every mtvideo output.

Older OpenPifpaf releases wrote ``bbox`` as ``[x1, y1, x2, y2]`` and no ``score`` (e.g. the KITTI
sample in the shared data); both are recognised: the box layout that agrees with the keypoints is
taken, and a missing score is computed as OpenPifpaf does (weighted sorted keypoint confidences).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal

import numpy as np

from mtvideo.errors import InputError
from mtvideo.io_utils import atomic_open
from mtvideo.pose.types import N_KEYPOINTS, Person

BboxFormat = Literal["auto", "xywh", "xyxy"]

#: OpenPifpaf's COCO person score weights: the three highest confidences count triple.
_SCORE_WEIGHTS = np.array([3.0] * 3 + [1.0] * (N_KEYPOINTS - 3)) / (3.0 * 3 + N_KEYPOINTS - 3)


@dataclass(frozen=True)
class PoseFrame:
    """The people of one frame.

    Attributes:
        index: 0-based frame index in the video.
        time_s: presentation time in seconds, or ``None`` when the file does not say.
        people: the people found in that frame.
    """

    index: int
    time_s: float | None
    people: list[Person] = field(default_factory=list)


def pifpaf_score(keypoints: np.ndarray) -> float:
    """OpenPifpaf's instance score from keypoint confidences (for files that lack ``score``)."""
    conf = np.sort(np.asarray(keypoints, dtype=np.float64)[:, 2])[::-1]
    return float(np.sum(_SCORE_WEIGHTS * conf))


def person_to_json(person: Person, digits: int = 2) -> dict[str, Any]:
    """OpenPifpaf's JSON dict for one person (``bbox`` as x, y, w, h)."""
    kps = person.keypoints.astype(np.float64)
    conf = kps[:, 2].copy()
    # keep found keypoints found after rounding, as OpenPifpaf does
    conf[conf > 0] = np.maximum(conf[conf > 0], 10.0 ** -(digits + 1))
    flat: list[float] = []
    for (x, y), c in zip(kps[:, :2], conf, strict=True):
        flat += [round(float(x), digits), round(float(y), digits), round(float(c), digits + 1)]
    x1, y1, x2, y2 = (float(v) for v in person.bbox)
    return {
        "keypoints": flat,
        "bbox": [round(v, digits) for v in (x1, y1, x2 - x1, y2 - y1)],
        "score": max(0.001, round(person.score, 3)),
        "category_id": 1,
    }


def _numbers(value: Any, count: int, what: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count:
        got = f"{len(value)} values" if isinstance(value, list) else type(value).__name__
        raise ValueError(f"'{what}' must be a list of {count} numbers, got {got}")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ValueError(f"'{what}' must hold only numbers")
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"'{what}' holds a NaN or infinite value")
    return array


def _box_from_json(box: np.ndarray, kps: np.ndarray, bbox_format: BboxFormat) -> np.ndarray:
    """x1, y1, x2, y2 from a JSON box in the given (or the detected) layout."""
    as_xywh = np.array([box[0], box[1], box[0] + box[2], box[1] + box[3]])
    if bbox_format == "xywh":
        return as_xywh
    if bbox_format == "xyxy":
        return box
    if box[2] < box[0] or box[3] < box[1]:
        return as_xywh  # cannot be corners
    seen = kps[:, 2] > 0
    if not np.any(seen):
        return as_xywh  # current OpenPifpaf layout
    far = np.array([kps[seen, 0].max(), kps[seen, 1].max()])
    error_xywh = np.abs(as_xywh[2:] - far).sum()
    error_xyxy = np.abs(box[2:] - far).sum()
    return box if error_xyxy < error_xywh else as_xywh


def person_from_json(data: Any, bbox_format: BboxFormat = "auto") -> Person:
    """One person from OpenPifpaf's JSON dict; ``ValueError`` saying what is wrong."""
    if not isinstance(data, dict):
        raise ValueError(f"a person must be a JSON object, got {type(data).__name__}")
    if "keypoints" not in data:
        raise ValueError("a person has no 'keypoints'")
    kps = _numbers(data["keypoints"], 3 * N_KEYPOINTS, "keypoints").reshape(N_KEYPOINTS, 3)
    if np.any(kps[:, 2] < 0):
        raise ValueError("keypoint confidences must not be negative")
    if data.get("bbox") is not None:
        box = _box_from_json(_numbers(data["bbox"], 4, "bbox"), kps, bbox_format)
    else:
        seen = kps[:, 2] > 0
        pts = kps[seen, :2] if np.any(seen) else np.zeros((1, 2))
        box = np.concatenate([pts.min(axis=0), pts.max(axis=0)])
    score = data.get("score")
    if score is None:
        score = pifpaf_score(kps)
    elif isinstance(score, bool) or not isinstance(score, int | float) or not math.isfinite(score):
        raise ValueError(f"'score' must be a number, got {score!r}")
    return Person(keypoints=kps, bbox=box, score=float(score))


def _people(value: Any, bbox_format: BboxFormat) -> list[Person]:
    if not isinstance(value, list):
        raise ValueError(f"a frame's people must be a JSON list, got {type(value).__name__}")
    people = []
    for i, item in enumerate(value):
        try:
            people.append(person_from_json(item, bbox_format))
        except ValueError as exc:
            raise ValueError(f"person {i}: {exc}") from None
    return people


def read_pifpaf_json(path: str | Path, bbox_format: BboxFormat = "auto") -> list[Person]:
    """The people of one image from OpenPifpaf's per-image JSON (a list of person dicts)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("poses file not found", path) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a JSON poses file ({exc})", path) from None
    try:
        return _people(data, bbox_format)
    except ValueError as exc:
        raise InputError(str(exc), path) from None


def _frame_from_line(
    value: Any, line_no: int, bbox_format: BboxFormat, frame_base: int | None
) -> PoseFrame:
    if isinstance(value, list):
        return PoseFrame(index=line_no - 1, time_s=None, people=_people(value, bbox_format))
    if not isinstance(value, dict) or "predictions" not in value:
        raise ValueError("expected a JSON list of people or an object with 'predictions'")
    time_s = value.get("time_s")
    if time_s is not None and (isinstance(time_s, bool) or not isinstance(time_s, int | float)):
        raise ValueError(f"'time_s' must be a number, got {time_s!r}")
    if "frame" in value:
        frame = value["frame"]
        if isinstance(frame, bool) or not isinstance(frame, int):
            raise ValueError(f"'frame' must be an integer, got {frame!r}")
        # mtvideo files (with time_s) count from 0, openpifpaf.video from 1
        base = frame_base if frame_base is not None else (0 if "time_s" in value else 1)
        if frame < base:
            raise ValueError(f"'frame' {frame} is below the first frame number {base}")
        index = frame - base
    else:
        index = line_no - 1
    return PoseFrame(
        index=index,
        time_s=None if time_s is None else float(time_s),
        people=_people(value["predictions"], bbox_format),
    )


def iter_poses(
    path: str | Path,
    bbox_format: BboxFormat = "auto",
    frame_base: int | None = None,
    image_size: tuple[int, int] | None = None,
) -> Iterator[PoseFrame]:
    """Frames of a poses file: JSON lines (one frame per line) or a single per-image JSON list.

    ``frame_base`` is the number of the first frame in the file's ``frame`` fields; ``None``
    means 0 for mtvideo files and 1 for ``openpifpaf.video`` output. With ``image_size``
    (width, height) every found keypoint must lie within one image size of the image
    (:func:`check_keypoints_in_image`). Raises :class:`InputError` naming the file and line of
    the first malformed entry.
    """
    path = Path(path)
    try:
        fh = open(path, encoding="utf-8")  # noqa: SIM115 - closed by the with-block below
    except FileNotFoundError:
        raise InputError("poses file not found", path) from None
    except OSError as exc:
        raise InputError(f"cannot read poses file ({exc.strerror})", path) from None
    with fh:
        try:
            first = fh.read(1)
            while first.isspace():
                first = fh.read(1)
            if first == "[":  # could be one pretty-printed per-image list
                text = first + fh.read()
                try:
                    whole = json.loads(text)
                except json.JSONDecodeError:
                    lines: Iterable[str] = text.splitlines()
                else:
                    try:
                        people = _people(whole, bbox_format)
                        if image_size is not None:
                            check_keypoints_in_image(people, image_size)
                    except ValueError as exc:
                        raise InputError(str(exc), path) from None
                    yield PoseFrame(index=0, time_s=None, people=people)
                    return
            else:
                lines = _prepend(first, fh)
            yield from _iter_lines(lines, path, bbox_format, frame_base, image_size)
        except UnicodeDecodeError as exc:
            raise InputError(f"not a text poses file ({exc.reason})", path) from None


def _prepend(first: str, fh: IO[str]) -> Iterator[str]:
    rest = fh.readline()
    yield first + rest
    yield from fh


def check_keypoints_in_image(people: list[Person], image_size: tuple[int, int]) -> None:
    """``ValueError`` naming the first found keypoint (confidence > 0) that lies more than one
    image size beyond the image's edges. Joints just outside the frame are real (people cut by
    its border); one that far is a corrupt value or poses of a video of another size, and would
    place a person kilometres away."""
    w, h = image_size
    for i, person in enumerate(people):
        kps = person.keypoints
        far = (kps[:, 2] > 0) & (
            (kps[:, 0] < -w) | (kps[:, 0] > 2 * w) | (kps[:, 1] < -h) | (kps[:, 1] > 2 * h)
        )
        if np.any(far):
            k = int(np.argmax(far))
            x, y = float(kps[k, 0]), float(kps[k, 1])
            raise ValueError(
                f"person {i}: keypoint {k} at ({x:g}, {y:g}) lies far outside the {w}x{h} "
                "image (more than one image size beyond its edges); poses of another video?"
            )


def _iter_lines(
    lines: Iterable[str],
    path: Path,
    bbox_format: BboxFormat,
    frame_base: int | None,
    image_size: tuple[int, int] | None = None,
) -> Iterator[PoseFrame]:
    previous = -1
    for line_no, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            value = json.loads(line)
            frame = _frame_from_line(value, line_no, bbox_format, frame_base)
            if image_size is not None:
                check_keypoints_in_image(frame.people, image_size)
        except json.JSONDecodeError as exc:
            raise InputError(f"line {line_no}: malformed JSON ({exc.msg})", path) from None
        except ValueError as exc:
            raise InputError(f"line {line_no}: {exc}", path) from None
        if frame.index <= previous:
            raise InputError(
                f"line {line_no}: frame {frame.index} does not come after frame {previous}", path
            )
        previous = frame.index
        yield frame


def read_poses(
    path: str | Path,
    bbox_format: BboxFormat = "auto",
    frame_base: int | None = None,
    image_size: tuple[int, int] | None = None,
) -> list[PoseFrame]:
    """All frames of a poses file; see :func:`iter_poses`."""
    return list(iter_poses(path, bbox_format, frame_base, image_size))


class PoseJsonlWriter:
    """Write poses as JSON lines, one frame per line, atomically.

    Each line is ``{"frame": index, "time_s": t, "predictions": [person, ...]}`` with frames
    numbered from 0. The file appears under its name only when the writer is closed without an
    error. Use as a context manager::

        with PoseJsonlWriter("poses.jsonl") as sink:
            sink.write(frame.index, frame.time_s, people)
    """

    def __init__(self, path: str | Path, digits: int = 2) -> None:
        self.path = Path(path)
        self.digits = digits
        self.frames = 0
        self.people = 0
        self._cm: Any = None
        self._fh: IO[str] | None = None

    def __enter__(self) -> PoseJsonlWriter:
        self._cm = atomic_open(self.path, "w")
        self._fh = self._cm.__enter__()
        return self

    def write(self, index: int, time_s: float | None, people: Iterable[Person]) -> None:
        if self._fh is None:
            raise RuntimeError("PoseJsonlWriter.write outside its with-block")
        predictions = [person_to_json(p, self.digits) for p in people]
        record = {
            "frame": int(index),
            "time_s": None if time_s is None else round(float(time_s), 6),
            "predictions": predictions,
        }
        self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
        self.frames += 1
        self.people += len(predictions)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        cm, self._cm, self._fh = self._cm, None, None
        cm.__exit__(exc_type, exc, tb)
