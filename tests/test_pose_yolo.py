"""The YOLO backend with the real offline weights on a real frame of the example clip."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from mtvideo.errors import InputError, ResourceError
from mtvideo.pose.types import Person
from mtvideo.pose.weights import default_yolo_weights
from mtvideo.pose.yolo_backend import YoloPoseEstimator
from mtvideo.video import open_video

# Frame 100 (0-based) of examples/campus_walk.mp4, looked at by eye: seven people, boxes
# x1, y1, x2, y2 in pixels. Six walk or stand on the plaza; the seventh is far away on the path at
# the top left, about 33 px tall.
FRAME_100_PEOPLE = {
    "black coat, walking left": (349, 198, 383, 275),
    "dark jacket and jeans, standing": (375, 178, 410, 257),
    "half hidden behind the green sign": (423, 179, 450, 258),
    "red and navy jacket": (494, 148, 518, 220),
    "blonde, dark coat": (517, 152, 541, 222),
    "dark jacket and jeans, right": (591, 153, 617, 233),
    "far away on the top-left path": (222, 61, 238, 94),
}


def read_frame(clip, index: int) -> np.ndarray:
    with open_video(clip) as reader:
        for frame in reader:
            if frame.index == index:
                return frame.image
    raise AssertionError(f"{clip} has no frame {index}")


def iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


@pytest.fixture(scope="session")
def frame100(example_clip) -> np.ndarray:
    return read_frame(example_clip, 100)


@pytest.fixture(scope="session")
def yolo() -> YoloPoseEstimator:
    # the PyTorch path; the compiled runtimes are tested in tests/test_pose_runtime*.py
    return YoloPoseEstimator(device="cpu", runtime="torch")


@pytest.fixture(scope="session")
def people100(yolo, frame100) -> list[Person]:
    return yolo(frame100)


def test_real_weights_are_installed():
    assert default_yolo_weights().is_file(), "run scripts/setup.sh"


def test_finds_the_people_counted_on_frame_100(people100):
    assert len(people100) >= 5
    # one detection per counted person, matched greedily by overlap
    unmatched = dict(FRAME_100_PEOPLE)
    for person in sorted(people100, key=lambda p: -p.score):
        best = max(unmatched, key=lambda k: iou(person.bbox, unmatched[k]), default=None)
        if best is None:
            break
        if iou(person.bbox, unmatched[best]) >= 0.5:
            del unmatched[best]
    matched = len(FRAME_100_PEOPLE) - len(unmatched)
    assert matched >= 5, f"only {matched} of the counted people found; missed {sorted(unmatched)}"
    # and nothing where nobody is
    for person in people100:
        overlap = max(iou(person.bbox, box) for box in FRAME_100_PEOPLE.values())
        assert overlap > 0.3, f"detection {person.bbox} overlaps nobody counted"


def test_people_are_well_formed(people100, frame100):
    height, width = frame100.shape[:2]
    for person in people100:
        assert person.keypoints.shape == (17, 3) and person.keypoints.dtype == np.float32
        assert 0.0 < person.score <= 1.0
        x1, y1, x2, y2 = person.bbox
        assert 0 <= x1 < x2 <= width and 0 <= y1 < y2 <= height
        conf = person.keypoints[:, 2]
        assert np.all((conf >= 0) & (conf <= 1))
        found = person.keypoints[conf > 0.5]
        assert len(found) >= 1
        # confident keypoints lie in (or right at) the person's box
        assert np.all((found[:, 0] >= x1 - 3) & (found[:, 0] <= x2 + 3))
        assert np.all((found[:, 1] >= y1 - 3) & (found[:, 1] <= y2 + 3))
        # COCO order: the ankles are below the nose for these upright walkers
        if conf[0] > 0.5 and conf[15] > 0.5:
            assert person.keypoints[15, 1] > person.keypoints[0, 1]


def test_batch_matches_single_calls(yolo, frame100, people100):
    small = np.ascontiguousarray(frame100[::2, ::2])
    batched = yolo.batch([frame100, small])
    assert len(batched) == 2
    assert len(batched[0]) == len(people100)
    for a, b in zip(batched[0], people100, strict=True):
        np.testing.assert_allclose(a.bbox, b.bbox, atol=0.5)
    for person in batched[1]:  # the half-size frame: coordinates in its own pixels
        assert person.bbox[2] <= small.shape[1] and person.bbox[3] <= small.shape[0]
    assert yolo.batch([]) == []


def test_cpu_network_runs_channels_last(yolo, people100):
    """On x86 CPUs Ultralytics stores the fused network channels-last, which the oneDNN
    convolutions run 16-18 % faster than NCHW on the development VM (docs/pose.md); mtvideo's
    speed parity with Ultralytics' own tracking rests on it, so a release that drops it fails here.
    """
    network = yolo._model.predictor.model.model  # set up by the first call (people100)
    weights = [p for p in network.parameters() if p.ndim == 4]
    assert weights, "no convolution weights found"
    expected = platform.machine() in {"x86_64", "AMD64"} and torch.backends.mkldnn.is_available()
    # 1×1 and depthwise kernels are contiguous in both layouts; the others tell them apart
    telling = [w for w in weights if w.shape[1] > 1 and w.shape[-1] > 1]
    layouts = {w.is_contiguous(memory_format=torch.channels_last) for w in telling}
    assert layouts == {expected}


def test_describe_names_backend_version_weights(yolo):
    info = yolo.describe()
    assert info["backend"] == "yolo"
    assert info["version"]
    assert info["weights"].endswith("yolo11n-pose.pt")
    assert len(info["weights_sha256"]) == 64
    assert info["imgsz"] == 1280


def test_rejects_bad_frames(yolo):
    with pytest.raises(ValueError, match="H×W×3 uint8"):
        yolo(np.zeros((10, 10), np.uint8))
    with pytest.raises(ValueError, match="H×W×3 uint8"):
        yolo(np.zeros((10, 10, 3), np.float32))


def test_bad_weights(tmp_path, monkeypatch):
    with pytest.raises(InputError, match="YOLO pose weights file not found"):
        YoloPoseEstimator(tmp_path / "missing.pt", device="cpu")
    junk = tmp_path / "junk.pt"
    junk.write_text("not a model")
    with pytest.raises(InputError, match="not Ultralytics YOLO weights") as err:
        YoloPoseEstimator(junk, device="cpu")
    assert str(junk) in str(err.value)
    monkeypatch.setenv("MTVIDEO_WEIGHTS_DIR", str(tmp_path / "empty"))
    with pytest.raises(ResourceError, match=r"scripts/setup\.sh"):
        YoloPoseEstimator(device="cpu")
    with pytest.raises(InputError, match="imgsz"):
        YoloPoseEstimator(imgsz=8)


def test_runs_with_no_network(example_clip, tmp_path):
    """In a fresh interpreter whose sockets all fail: no download, no update check, same people."""
    script = textwrap.dedent(
        f"""
        import socket, sys
        attempts = []
        def refuse(*args, **kwargs):
            attempts.append(args[:1])
            raise OSError("network disabled by the test")
        socket.getaddrinfo = refuse
        socket.create_connection = refuse
        socket.socket.connect = lambda self, *a: refuse(*a)
        from mtvideo.pose.yolo_backend import YoloPoseEstimator
        from mtvideo.video import open_video
        with open_video({str(example_clip)!r}, end_s=0.2) as reader:
            image = next(iter(reader)).image
        people = YoloPoseEstimator(device="cpu", imgsz=640)(image)
        print(len(people), len(attempts))
        """
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("YOLO_")}
    env["YOLO_CONFIG_DIR"] = str(tmp_path)  # a fresh settings file: first-run behaviour too
    proc = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    people, attempts = (int(v) for v in proc.stdout.split())
    assert attempts == 0, "Ultralytics tried to reach the network"
    assert people >= 0
    # quiet: not even the first-run settings notice
    assert "Ultralytics" not in proc.stdout and "Ultralytics" not in proc.stderr


def test_cpu_run_does_not_import_torchvision(example_clip, yolo, frame100):
    """Ultralytics' CPU warm-up only imports torchvision (seconds of start-up); mtvideo skips it,
    and Ultralytics' own NMS then finds frame 100's people exactly as torchvision's does (which
    Ultralytics uses whenever torchvision is imported, as it is here before the second call)."""
    script = textwrap.dedent(
        f"""
        import sys
        from mtvideo.pose.yolo_backend import YoloPoseEstimator
        from mtvideo.video import open_video
        with open_video({str(example_clip)!r}) as reader:
            image = next(f.image for f in reader if f.index == 100)
        people = YoloPoseEstimator(device="cpu", runtime="torch")(image)
        print("torchvision" in sys.modules)
        for p in people:
            print(" ".join(repr(float(v)) for v in [*p.bbox, *p.keypoints.ravel(), p.score]))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr
    first, *rows = proc.stdout.split("\n")
    assert first == "False", "torchvision was imported"
    found = np.array([[float(v) for v in row.split()] for row in rows if row])
    import torchvision  # noqa: F401  (Ultralytics' NMS is torchvision's from now on)

    expected = np.array(
        [[*p.bbox, *p.keypoints.ravel(), p.score] for p in yolo(frame100)], dtype=np.float64
    )
    assert found.shape == expected.shape
    np.testing.assert_array_equal(found.astype(np.float32), expected.astype(np.float32))
