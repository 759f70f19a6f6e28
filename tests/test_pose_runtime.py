"""Compiled runtimes of the YOLO network: the input shape, the cache, and the fall-backs.

The agreement of the compiled networks with PyTorch on real frames is in
tests/test_pose_runtime_agreement.py; here the cache is exercised with a copy of the real weights
in a temporary folder, so its compiled models live there too.
"""

from __future__ import annotations

import json
import logging
import shutil
import sys

import numpy as np
import pytest

from mtvideo.pose.runtimes import OPENVINO, TORCH, choose_runtime
from mtvideo.pose.runtimes.cache import MANIFEST
from mtvideo.pose.runtimes.letterbox import letterbox_shape
from mtvideo.pose.weights import default_yolo_weights
from mtvideo.pose.yolo_backend import YoloPoseEstimator, import_ultralytics
from mtvideo.video import open_video

#: a smaller inference size than the default keeps these tests short and still finds people
IMGSZ = 960


@pytest.fixture(scope="module")
def frame(example_clip) -> np.ndarray:
    with open_video(example_clip) as reader:
        for decoded in reader:
            if decoded.index == 100:
                return decoded.image
    raise AssertionError("the example clip has no frame 100")


@pytest.fixture
def weights(tmp_path):
    """A copy of the real weights, so that its compiled-model cache is this test's own."""
    copy = tmp_path / "weights" / "yolo11n-pose.pt"
    copy.parent.mkdir()
    shutil.copyfile(default_yolo_weights(), copy)
    return copy


@pytest.fixture(scope="module")
def torch_people(frame):
    return YoloPoseEstimator(device="cpu", imgsz=IMGSZ, runtime="torch")(frame)


def cache_entries(weights):
    return sorted((weights.parent / f"{weights.stem}.compiled").glob("openvino-*"))


def assert_same_people(people, reference):
    assert len(people) == len(reference) > 0
    for a, b in zip(people, reference, strict=True):
        np.testing.assert_allclose(a.bbox, b.bbox, atol=0.05)
        np.testing.assert_allclose(a.keypoints[:, :2], b.keypoints[:, :2], atol=0.05)


@pytest.mark.parametrize(
    ("height", "width", "imgsz"),
    [(576, 768, 1280), (1080, 1920, 1280), (480, 640, 640), (1000, 333, 1280), (97, 1280, 960)],
)
def test_letterbox_shape_is_that_of_the_pytorch_path(height, width, imgsz):
    """The exported input has the shape Ultralytics' own letterbox gives a PyTorch model."""
    import_ultralytics()
    from ultralytics.data.augment import LetterBox

    image = np.zeros((height, width, 3), np.uint8)
    boxed = LetterBox(new_shape=(imgsz, imgsz), auto=True, stride=32)(image=image)
    assert letterbox_shape(height, width, imgsz) == boxed.shape[:2]


def test_example_clip_is_not_padded_to_a_square():
    assert letterbox_shape(576, 768, 1280) == (960, 1280)


@pytest.mark.slow  # exports the network (10-40 s on the shared VM)
def test_export_is_cached_and_loaded_on_the_next_run(weights, frame, torch_people, caplog):
    caplog.set_level(logging.INFO, logger="mtvideo.pose")
    first = YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)
    assert_same_people(first(frame), torch_people)
    (entry,) = cache_entries(weights)
    manifest = json.loads((entry / MANIFEST).read_text())
    assert (manifest["key"]["height"], manifest["key"]["width"]) == (736, 960)
    assert manifest["key"]["weights_sha256"] == first.describe()["weights_sha256"]
    assert first.describe()["runtime"] == OPENVINO
    assert first.describe()["compiled_models"][0]["input_hw"] == [736, 960]
    assert any("exporting" in r.getMessage() for r in caplog.records)

    caplog.clear()
    stamp = (entry / MANIFEST).stat().st_mtime_ns
    second = YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)
    assert_same_people(second(frame), torch_people)
    assert not any("exporting" in r.getMessage() for r in caplog.records)
    assert cache_entries(weights) == [entry]
    assert (entry / MANIFEST).stat().st_mtime_ns == stamp


@pytest.mark.slow  # exports the network (10-40 s on the shared VM)
def test_corrupt_cache_is_rebuilt(weights, frame, torch_people, caplog):
    YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)(frame)
    (entry,) = cache_entries(weights)
    (binary,) = entry.rglob("*.bin")
    size = binary.stat().st_size
    with open(binary, "r+b") as fh:  # an export cut short
        fh.truncate(size // 2)
    caplog.set_level(logging.INFO, logger="mtvideo.pose")
    estimator = YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)
    assert_same_people(estimator(frame), torch_people)
    assert estimator.describe()["runtime"] == OPENVINO
    assert any("exporting" in r.getMessage() for r in caplog.records)
    assert binary.stat().st_size == size
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


def test_unusable_cache_falls_back_to_pytorch_in_one_line(
    weights, frame, torch_people, tmp_path, monkeypatch, caplog
):
    """Neither cache folder can be created (each path is taken by a file): the run goes on in
    PyTorch and says so once."""
    (weights.parent / f"{weights.stem}.compiled").write_text("not a folder")
    blocker = tmp_path / "cache-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("MTVIDEO_CACHE", str(blocker))
    caplog.set_level(logging.WARNING)
    estimator = YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)
    assert_same_people(estimator(frame), torch_people)
    assert_same_people(estimator(frame), torch_people)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1
    assert "PyTorch" in warnings[0] and "cache" in warnings[0]
    assert "\n" not in warnings[0]
    info = estimator.describe()
    assert info["runtime"] == TORCH and info["runtime_requested"] == OPENVINO
    assert "no writable cache folder" in info["runtime_fallback_reason"]


def test_absent_runtime_falls_back_to_pytorch_in_one_line(
    weights, frame, torch_people, monkeypatch, caplog
):
    monkeypatch.setitem(sys.modules, "openvino", None)  # what `import openvino` sees uninstalled
    caplog.set_level(logging.WARNING)
    estimator = YoloPoseEstimator(weights, device="cpu", imgsz=IMGSZ, runtime=OPENVINO)
    assert_same_people(estimator(frame), torch_people)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and "openvino does not import" in warnings[0]
    assert estimator.describe()["runtime"] == TORCH
    assert not cache_entries(weights)


def test_auto_takes_openvino_and_else_pytorch(monkeypatch):
    """ONNX Runtime was measured slower than PyTorch (docs/pose.md): auto never takes it."""
    assert choose_runtime("auto").runtime == OPENVINO
    monkeypatch.setitem(sys.modules, "openvino", None)
    choice = choose_runtime("auto")
    assert choice.runtime == TORCH and choice.fallback is None
    assert choose_runtime("onnxruntime").runtime == "onnxruntime"
    assert choose_runtime("torch").runtime == TORCH


def test_unknown_runtime_is_an_input_error():
    from mtvideo.errors import InputError
    from mtvideo.pipeline.settings import PoseSettings

    with pytest.raises(InputError, match="--runtime"):
        YoloPoseEstimator(device="cpu", runtime="tensorrt")
    with pytest.raises(InputError, match="--runtime must be one of auto, torch"):
        PoseSettings(runtime="fast")


def test_doctor_names_the_runtime_auto_runs(monkeypatch):
    from mtvideo.doctor import _pose_runtime  # one of run_checks(), without the slow others

    check = _pose_runtime()
    assert check.status == "ok" and check.detail.startswith("auto runs openvino")
    monkeypatch.setitem(sys.modules, "openvino", None)
    check = _pose_runtime()
    assert check.status == "warn" and check.detail.startswith("auto runs torch")
    assert "openvino not importable" in check.detail


def test_pose_auto_passes_the_runtime_to_its_yolo_fallback():
    """``--pose auto`` (the default) falls back to YOLO here, and that YOLO runs the runtime the
    settings ask for: the default run must not silently lose the compiled network."""
    from mtvideo.pose.select import openpifpaf_unavailable, select_estimator

    if openpifpaf_unavailable(None) is None:
        pytest.skip("OpenPifpaf's checkpoint is available here, so auto does not pick YOLO")
    selection = select_estimator("auto", device="cpu", runtime="auto")
    info = selection.estimator.describe()
    assert info["runtime_requested"] == "auto"
    assert info["runtime"] == choose_runtime("auto").runtime
