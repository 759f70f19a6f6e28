"""Choosing a pose backend by name, the registry, devices, and option checks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mtvideo.errors import InputError
from mtvideo.pose.base import (
    PoseEstimator,
    backend_class,
    backend_names,
    create_estimator,
    register_backend,
    resolve_device,
)
from mtvideo.pose.select import pose_choices, select_estimator
from mtvideo.pose.types import Person


class _Fixed(PoseEstimator):
    """A stand-in backend: one person at the frame's centre."""

    name = "fixed"
    model_keypoint_threshold = 0.2

    def __call__(self, frame_rgb):
        h, w = frame_rgb.shape[:2]
        kps = np.zeros((17, 3), np.float32)
        kps[:, :2] = (w / 2, h / 2)
        return [Person(keypoints=kps, bbox=(0, 0, w, h), score=1.0)]


def test_choices_and_registry():
    assert pose_choices()[:1] == ("auto",)
    assert {"openpifpaf", "yolo"} <= set(backend_names())
    assert backend_class("yolo").name == "yolo"
    assert backend_class("openpifpaf").name == "openpifpaf"


@pytest.mark.parametrize("name", ["pifpaf", "YOLO", "", "auto "])
def test_unknown_backend_name(name):
    with pytest.raises(InputError, match="unknown pose backend") as err:
        select_estimator(name)
    assert "auto, openpifpaf, yolo" in str(err.value)
    with pytest.raises(InputError, match="unknown pose backend"):
        create_estimator(name)


def test_register_a_backend(monkeypatch):
    from mtvideo.pose import base

    monkeypatch.setattr(base, "_BACKENDS", dict(base._BACKENDS))
    monkeypatch.setitem(globals(), "_Fixed", _Fixed)
    register_backend("fixed", f"{__name__}:_Fixed")
    estimator = create_estimator("fixed")
    frames = [np.zeros((4, 6, 3), np.uint8)] * 3
    assert [len(p) for p in estimator.batch(frames)] == [1, 1, 1]  # default batch: one by one
    assert estimator.describe() == {"backend": "fixed"}
    with pytest.raises(ValueError, match="module:attribute"):
        register_backend("bad", "no_colon")


def test_options_must_fit_the_backend():
    with pytest.raises(InputError, match="--imgsz: not an option of --pose openpifpaf"):
        select_estimator("openpifpaf", imgsz=640)
    with pytest.raises(InputError, match="--long-edge, --keypoint-threshold"):
        select_estimator("yolo", long_edge=641, keypoint_threshold=0.2)
    with pytest.raises(TypeError, match="unknown options: size"):
        select_estimator("yolo", size=3)


def test_explicit_yolo_describes_itself():
    selection = select_estimator("yolo", device="cpu", imgsz=640, conf=0.3)
    info = selection.describe()
    assert selection.name == "yolo" and selection.fallback is None
    assert info["requested"] == "yolo" and info["imgsz"] == 640 and info["conf"] == 0.3
    assert "fallback_reason" not in info


def test_devices():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type in ("cpu", "cuda")
    with pytest.raises(InputError, match="--device must be"):
        resolve_device("gpu")
    if not torch.cuda.is_available():
        with pytest.raises(InputError, match="CUDA is not available"):
            resolve_device("cuda")
