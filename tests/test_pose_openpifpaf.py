"""The OpenPifpaf backend through its real code path, offline.

No pretrained checkpoint can be downloaded here, so a network is built from scratch with
OpenPifpaf's own factory (the shufflenetv2k16 architecture, COCO keypoint heads), saved in
OpenPifpaf's checkpoint format and loaded through our loader by path and by name (from a torch
hub cache in ``tmp_path``) and run on a real frame. Its weights are random, so to check what comes
out, one test plants the fields of a known person in the network's output and expects OpenPifpaf's
decoder, through our pre- and post-processing, to return that person at the same frame pixels.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from mtvideo.compat import import_openpifpaf
from mtvideo.errors import InputError, ResourceError
from mtvideo.pose import openpifpaf_backend as opb
from mtvideo.pose.select import select_estimator
from mtvideo.pose.weights import openpifpaf_checkpoint_urls
from mtvideo.video import open_video

openpifpaf = import_openpifpaf()
LONG_EDGE = 257  # small, to keep the CPU time down


@pytest.fixture(scope="session")
def frame100(example_clip) -> np.ndarray:
    with open_video(example_clip) as reader:
        for frame in reader:
            if frame.index == 100:
                return frame.image
    raise AssertionError("no frame 100")


@pytest.fixture(scope="session")
def scratch_checkpoint(tmp_path_factory) -> Path:
    """A from-scratch shufflenetv2k16 in OpenPifpaf's checkpoint format."""
    from openpifpaf.plugins.coco import CocoKp

    torch.manual_seed(0)
    net, epoch = openpifpaf.network.Factory(base_name="shufflenetv2k16").factory(
        head_metas=CocoKp().head_metas
    )
    path = tmp_path_factory.mktemp("ckpt") / "shufflenetv2k16-scratch.pkl"
    torch.save({"model": net, "epoch": epoch, "meta": {"note": "random weights"}}, path)
    return path


@pytest.fixture(scope="session")
def estimator(scratch_checkpoint) -> opb.OpenPifpafEstimator:
    return opb.OpenPifpafEstimator(scratch_checkpoint, device="cpu", long_edge=LONG_EDGE)


@pytest.fixture
def hub_cache(tmp_path, monkeypatch) -> Path:
    """An empty torch hub cache (OpenPifpaf's download folder) for one test."""
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "torch"))
    folder = Path(torch.hub.get_dir()) / "checkpoints"
    assert str(folder).startswith(str(tmp_path))
    return folder


@pytest.fixture
def no_network(monkeypatch):
    """Every name lookup fails, as on a machine without internet."""

    def refuse(*args, **kwargs):
        raise socket.gaierror(socket.EAI_NONAME, "network disabled by the test")

    monkeypatch.setattr(socket, "getaddrinfo", refuse)


def test_defaults_are_openpifpaf_defaults():
    cpp = torch.classes.openpifpaf_decoder.CifCaf
    nms = torch.classes.openpifpaf_decoder_utils.NMSKeypoints
    assert cpp.get_keypoint_threshold() == pytest.approx(opb.DEFAULT_KEYPOINT_THRESHOLD)
    assert nms.get_instance_threshold() == pytest.approx(opb.DEFAULT_INSTANCE_THRESHOLD)


def test_loads_by_path_and_runs_on_a_real_frame(estimator, frame100):
    people = estimator(frame100)
    assert isinstance(people, list)
    for person in people:  # random weights: any number, but well formed and in the frame
        assert person.keypoints.shape == (17, 3)
        assert np.all(person.keypoints[:, 2] >= 0) and np.all(person.keypoints[:, 2] <= 1)
    batched = estimator.batch([frame100, frame100])
    assert len(batched) == 2 and len(batched[0]) == len(people)
    info = estimator.describe()
    assert info["backend"] == "openpifpaf" and info["version"] == openpifpaf.__version__
    assert info["long_edge"] == LONG_EDGE and len(info["weights_sha256"]) == 64


# A standing person drawn on the man in the dark jacket and jeans of frame 100 (x, y pixels).
PLANTED = np.array(
    [[392, 186], [394, 184], [390, 184], [397, 185], [387, 185], [401, 196], [383, 196],
     [405, 212], [379, 212], [407, 226], [377, 226], [398, 226], [386, 226], [400, 242],
     [385, 242], [401, 256], [384, 256]],
    dtype=np.float64,
)  # fmt: skip


@contextlib.contextmanager
def planted_fields(estimator, frame, points):
    """Make the network output CIF/CAF fields of one person at ``points`` (frame pixels).

    A forward hook replaces the random network's output, so everything after it is the real
    thing: our preprocessing, OpenPifpaf's C++ CifCaf decoder, the inverse transform.
    """
    import PIL.Image

    cif_meta, caf_meta = estimator._model.head_metas[:2]
    _, _, meta = estimator._preprocess(PIL.Image.fromarray(frame), [], {})
    cells = (points * meta["scale"] - meta["offset"]) / cif_meta.stride  # field coordinates

    def hook(_module, _inputs, outputs):
        cif, caf = torch.zeros_like(outputs[0]), torch.zeros_like(outputs[1])
        height, width = cif.shape[-2:]
        for j, (x, y) in enumerate(cells):
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    cy, cx = round(y) + dy, round(x) + dx
                    if 0 <= cy < height and 0 <= cx < width:
                        cif[:, j, :, cy, cx] = torch.tensor([0.0, 0.9, x, y, 1.0])
        for c, (a, b) in enumerate(caf_meta.skeleton):
            (x1, y1), (x2, y2) = cells[a - 1], cells[b - 1]
            for t in np.linspace(0.0, 1.0, 5):
                cy, cx = round(y1 + (y2 - y1) * t), round(x1 + (x2 - x1) * t)
                caf[:, c, :, cy, cx] = torch.tensor([0.0, 0.9, x1, y1, x2, y2, 1.0, 1.0])
        return (cif, caf, *outputs[2:])

    handle = estimator._model.register_forward_hook(hook)
    try:
        yield
    finally:
        handle.remove()


def test_decodes_a_planted_person_at_its_frame_pixels(estimator, frame100):
    with planted_fields(estimator, frame100, PLANTED):
        people = estimator(frame100)
    assert len(people) == 1
    person = people[0]
    found = person.keypoints[:, 2] > 0
    assert found.sum() >= 15
    np.testing.assert_allclose(person.keypoints[found, :2], PLANTED[found], atol=1.0)
    x1, y1, x2, y2 = person.bbox
    assert x1 <= PLANTED[:, 0].min() and x2 >= PLANTED[:, 0].max()
    assert y1 <= PLANTED[:, 1].min() and y2 >= PLANTED[:, 1].max()
    assert 0.0 < person.score < 1.0


def test_thresholds_act_on_the_decoder(scratch_checkpoint, estimator, frame100):
    cpp = torch.classes.openpifpaf_decoder.CifCaf
    before = cpp.get_keypoint_threshold()
    with planted_fields(estimator, frame100, PLANTED):
        (person,) = estimator(frame100)
    strict_kp = opb.OpenPifpafEstimator(
        scratch_checkpoint, device="cpu", long_edge=LONG_EDGE, keypoint_threshold=0.33
    )
    with planted_fields(strict_kp, frame100, PLANTED):
        (strict_person,) = strict_kp(frame100)
    assert (strict_person.keypoints[:, 2] > 0).sum() < (person.keypoints[:, 2] > 0).sum()
    assert np.all(strict_person.keypoints[strict_person.keypoints[:, 2] > 0, 2] >= 0.33)
    strict_instance = opb.OpenPifpafEstimator(
        scratch_checkpoint, device="cpu", long_edge=LONG_EDGE, instance_threshold=0.95
    )
    with planted_fields(strict_instance, frame100, PLANTED):
        assert strict_instance(frame100) == []
    assert cpp.get_keypoint_threshold() == before  # OpenPifpaf's global state is restored


def test_decoded_poses_map_back_to_frame_pixels(estimator, frame100):
    """An OpenPifpaf annotation at known network-input pixels lands at the right frame pixels."""
    import PIL.Image

    tensor, _, meta = estimator._preprocess(PIL.Image.fromarray(frame100), [], {})
    assert max(tensor.shape[1:]) == LONG_EDGE  # rescaled, padded to 16·k + 1
    cif, caf = estimator._model.head_metas[:2]
    ann = openpifpaf.Annotation(cif.keypoints, caf.skeleton, score_weights=cif.score_weights)
    data = np.zeros((17, 3), np.float32)
    data[:, 0] = 100.0 + np.arange(17)
    data[:, 1] = 50.0 + 4 * np.arange(17)
    data[:, 2] = 0.9
    data[16, 2] = 0.0
    ann.set(data, np.full(17, 2.0, np.float32))
    person = estimator._to_person(ann.inverse_transform(meta))
    scale = (768 - 1) / (LONG_EDGE - 1)  # long edge 768 → 257
    # within 1 %: the rescaled height is rounded to whole pixels
    np.testing.assert_allclose(person.keypoints[:16, 0], data[:16, 0] * scale, rtol=0.01)
    np.testing.assert_allclose(person.keypoints[:16, 1], data[:16, 1] * scale, rtol=0.01)
    assert person.keypoints[16, 2] == 0.0
    x1, y1, x2, y2 = person.bbox
    assert x1 < person.keypoints[:16, 0].min() and x2 > person.keypoints[:16, 0].max()
    assert y1 < person.keypoints[:16, 1].min() and y2 > person.keypoints[:16, 1].max()
    assert person.score == pytest.approx(ann.score, rel=1e-6)


def test_loads_by_name_from_the_hub_cache(scratch_checkpoint, hub_cache, frame100):
    url = openpifpaf_checkpoint_urls()["shufflenetv2k16"]
    hub_cache.mkdir(parents=True)
    cached = hub_cache / os.path.basename(url)
    cached.write_bytes(scratch_checkpoint.read_bytes())
    by_name = opb.OpenPifpafEstimator("shufflenetv2k16", device="cpu", long_edge=129)
    assert by_name.checkpoint_path == cached
    assert isinstance(by_name(frame100), list)
    # --pose auto takes OpenPifpaf when its checkpoint is there
    selection = select_estimator("auto", device="cpu", long_edge=129)
    assert selection.name == "openpifpaf" and selection.fallback is None
    assert selection.describe()["checkpoint"] == "shufflenetv2k16"


def test_offline_error_says_what_to_fetch(hub_cache, no_network):
    url = openpifpaf_checkpoint_urls()["shufflenetv2k16"]
    with pytest.raises(ResourceError) as err:
        opb.OpenPifpafEstimator("shufflenetv2k16", device="cpu")
    message = str(err.value)
    assert url in message  # the file to fetch
    assert str(hub_cache / os.path.basename(url)) in message  # where to put it
    assert "--pose yolo" in message and "offline" in message
    assert "\n" not in message
    assert not hub_cache.exists() or not any(hub_cache.iterdir())  # nothing half-written


def test_auto_falls_back_to_yolo_with_one_warning(hub_cache, no_network, caplog):
    with caplog.at_level(logging.WARNING, logger="mtvideo.pose.select"):
        selection = select_estimator("auto", device="cpu", imgsz=640)
    assert selection.name == "yolo"
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "\n" not in warnings[0].getMessage()
    assert "shufflenetv2k16" in warnings[0].getMessage()
    info = selection.describe()
    assert info["backend"] == "yolo" and info["requested"] == "auto"
    assert "not cached" in info["fallback_reason"]


def test_pinned_urls_are_openpifpafs():
    from mtvideo.pose.weights import PINNED_CHECKPOINT_URLS

    urls = openpifpaf_checkpoint_urls()
    assert {name: urls[name] for name in PINNED_CHECKPOINT_URLS} == PINNED_CHECKPOINT_URLS


def test_auto_falls_back_without_importing_openpifpaf(tmp_path):
    """On a machine without the default checkpoint (offline), ``--pose auto`` chooses YOLO
    without OpenPifpaf's import, 2-4 s of CPU that its own pose tracking never pays."""
    code = (
        "import socket, sys\n"
        "def refuse(*a, **k): raise socket.gaierror(socket.EAI_NONAME, 'offline')\n"
        "socket.getaddrinfo = refuse\n"
        "from mtvideo.pose.select import select_estimator\n"
        "s = select_estimator('auto', device='cpu', imgsz=640)\n"
        "print(s.name, 'openpifpaf' in sys.modules)"
    )
    env = {**os.environ, "TORCH_HOME": str(tmp_path / "torch")}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.split()[-2:] == ["yolo", "False"], out.stdout + out.stderr


def test_missing_checkpoint_path(tmp_path):
    missing = tmp_path / "nope.pkl"
    with pytest.raises(InputError, match="checkpoint file not found") as err:
        opb.OpenPifpafEstimator(missing, device="cpu")
    assert str(missing) in str(err.value)
    with pytest.raises(InputError, match="checkpoint file not found"):
        opb.OpenPifpafEstimator(str(missing), device="cpu")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"this is not a checkpoint\n", "not an OpenPifpaf checkpoint"),
        (b"", "not an OpenPifpaf checkpoint"),
        ("state_dict", "found OrderedDict"),
        ("no_model", "found dict"),
    ],
)
def test_non_checkpoint_files(tmp_path, content, message):
    path = tmp_path / "bad.pkl"
    if content == "state_dict":
        torch.save(torch.nn.Linear(2, 2).state_dict(), path)
    elif content == "no_model":
        torch.save({"epoch": 3}, path)
    else:
        path.write_bytes(content)
    with pytest.raises(InputError, match=message) as err:
        opb.OpenPifpafEstimator(path, device="cpu")
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_unknown_checkpoint_name():
    with pytest.raises(InputError, match="unknown OpenPifpaf checkpoint 'shufflenetv9'") as err:
        opb.OpenPifpafEstimator("shufflenetv9", device="cpu")
    assert "shufflenetv2k16" in str(err.value)  # lists the real ones


def test_bad_settings(scratch_checkpoint):
    with pytest.raises(InputError, match="long-edge"):
        opb.OpenPifpafEstimator(scratch_checkpoint, long_edge=4)
    with pytest.raises(InputError, match="keypoint threshold"):
        opb.OpenPifpafEstimator(scratch_checkpoint, keypoint_threshold=1.5)


@pytest.fixture
def served(scratch_checkpoint, tmp_path):
    """The scratch checkpoint served over HTTP on localhost, under hash-prefixed names."""
    import functools
    import hashlib
    import http.server
    import threading

    root = tmp_path / "served"
    root.mkdir()
    digest = hashlib.sha256(scratch_checkpoint.read_bytes()).hexdigest()
    good = root / f"k16-scratch-{digest[:8]}.pkl"
    good.write_bytes(scratch_checkpoint.read_bytes())
    bad = root / "k16-scratch-00000000.pkl"
    bad.write_bytes(scratch_checkpoint.read_bytes())
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(root))
    handler.log_message = lambda *args: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    yield {"good": f"{base}/{good.name}", "bad": f"{base}/{bad.name}"}
    server.shutdown()
    thread.join()


def test_downloads_a_named_checkpoint_into_the_cache(served, hub_cache, monkeypatch, frame100):
    monkeypatch.setitem(openpifpaf.CHECKPOINT_URLS, "shufflenetv2k16", served["good"])
    with pytest.raises(ResourceError, match="download disabled"):
        opb.OpenPifpafEstimator("shufflenetv2k16", device="cpu", download=False)
    est = opb.OpenPifpafEstimator("shufflenetv2k16", device="cpu", long_edge=129)
    assert est.checkpoint_path == hub_cache / os.path.basename(served["good"])
    assert est.checkpoint_path.is_file() and isinstance(est(frame100), list)


def test_corrupt_download_is_refused(served, hub_cache, monkeypatch):
    monkeypatch.setitem(openpifpaf.CHECKPOINT_URLS, "shufflenetv2k16", served["bad"])
    with pytest.raises(ResourceError, match="corrupt"):
        opb.OpenPifpafEstimator("shufflenetv2k16", device="cpu")
    assert not (hub_cache / os.path.basename(served["bad"])).exists()
