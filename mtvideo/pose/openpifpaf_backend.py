"""OpenPifpaf backend: the bottom-up multi-person estimator used by the MonoTransmotion paper.

The checkpoint is loaded by our own code (OpenPifpaf checkpoints are pickled whole models, which
torch >= 2.6 refuses under ``weights_only=True``, so only trusted files may be given), then
OpenPifpaf's own pieces do the rest: its model migration, its CifCaf decoder for the checkpoint's
heads, and its evaluation transforms (optional long-edge rescale, padding to a multiple of 16,
ImageNet normalisation), so results match ``python -m openpifpaf.predict``.

OpenPifpaf keeps its decoder thresholds in process-wide state; this backend sets its own values
only for the duration of each call and restores the previous ones afterwards (not thread-safe).
"""

from __future__ import annotations

import contextlib
import logging
import pickle
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mtvideo.errors import InputError, ResourceError
from mtvideo.io_utils import file_digest
from mtvideo.pose.base import PoseEstimator, check_frame, resolve_device
from mtvideo.pose.types import N_KEYPOINTS, Person
from mtvideo.pose.weights import (
    DEFAULT_OPENPIFPAF_CHECKPOINT,
    CheckpointSource,
    fetch_openpifpaf_checkpoint,
    resolve_openpifpaf_checkpoint,
)

LOG = logging.getLogger(__name__)

#: OpenPifpaf 0.13's own defaults (``--keypoint-threshold``, ``--instance-threshold``)
DEFAULT_KEYPOINT_THRESHOLD = 0.15
DEFAULT_INSTANCE_THRESHOLD = 0.15


def load_checkpoint(path: str | Path) -> Any:
    """Load an OpenPifpaf checkpoint file and return its network (``nets.Shell``), in eval mode.

    Raises :class:`InputError` when the file is not an OpenPifpaf checkpoint.
    """
    import torch

    from mtvideo.compat import import_openpifpaf

    openpifpaf = import_openpifpaf()
    path = Path(path)
    if not path.is_file():
        raise InputError("OpenPifpaf checkpoint file not found", path)
    try:
        # trusted file: OpenPifpaf checkpoints pickle the whole nn.Module
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except (
        pickle.UnpicklingError,
        zipfile.BadZipFile,
        EOFError,
        RuntimeError,
        ValueError,
        AttributeError,
        ImportError,
        TypeError,
        IndexError,
        KeyError,
    ) as exc:
        raise InputError(
            f"not an OpenPifpaf checkpoint (torch.load failed: {type(exc).__name__}: {exc})", path
        ) from None
    network = checkpoint.get("model") if isinstance(checkpoint, dict) else None
    if not isinstance(network, openpifpaf.network.nets.Shell):
        found = type(network if network is not None else checkpoint).__name__
        raise InputError(
            "not an OpenPifpaf checkpoint: expected a dict with an OpenPifpaf network under "
            f"'model', found {found}",
            path,
        )
    openpifpaf.network.model_migration.model_migration(network)
    network.eval()
    return network


@contextlib.contextmanager
def _decoder_thresholds(keypoint: float, instance: float) -> Iterator[None]:
    """Set OpenPifpaf's process-wide decoder thresholds for the duration of the block."""
    import torch

    cpp_cifcaf = torch.classes.openpifpaf_decoder.CifCaf
    nms = torch.classes.openpifpaf_decoder_utils.NMSKeypoints
    before = (
        cpp_cifcaf.get_keypoint_threshold(),
        nms.get_keypoint_threshold(),
        nms.get_instance_threshold(),
    )
    cpp_cifcaf.set_keypoint_threshold(keypoint)
    nms.set_keypoint_threshold(keypoint)
    nms.set_instance_threshold(instance)
    try:
        yield
    finally:
        cpp_cifcaf.set_keypoint_threshold(before[0])
        nms.set_keypoint_threshold(before[1])
        nms.set_instance_threshold(before[2])


class OpenPifpafEstimator(PoseEstimator):
    """OpenPifpaf CifCaf poses.

    Args:
        checkpoint: a released checkpoint name (downloaded once into torch's hub cache, as
            OpenPifpaf does) or the path of a local checkpoint file (trusted: it is unpickled).
        device: ``"cpu"``, ``"cuda"`` (or ``"cuda:N"``) or ``"auto"`` (CUDA when available).
        long_edge: rescale each frame so its long edge has this many pixels before the network
            (``None``: native size, as OpenPifpaf's default). Keypoints are always returned in the
            original frame's pixels.
        keypoint_threshold: keypoints below this confidence are dropped (confidence 0).
        instance_threshold: people whose score is below this are dropped.
        download: allow downloading a named checkpoint that is not cached yet.
    """

    name = "openpifpaf"
    #: the localizer's keypoint threshold: the confidence the training data was calibrated on
    model_keypoint_threshold = 0.15

    def __init__(
        self,
        checkpoint: str | Path | None = DEFAULT_OPENPIFPAF_CHECKPOINT,
        *,
        device: str = "auto",
        long_edge: int | None = None,
        keypoint_threshold: float = DEFAULT_KEYPOINT_THRESHOLD,
        instance_threshold: float = DEFAULT_INSTANCE_THRESHOLD,
        download: bool = True,
    ) -> None:
        if long_edge is not None and long_edge < 16:
            raise InputError(f"--long-edge must be at least 16 pixels, got {long_edge}")
        for label, value in (
            ("keypoint", keypoint_threshold),
            ("instance", instance_threshold),
        ):
            if not 0.0 <= value <= 1.0:
                raise InputError(f"the {label} threshold must lie in [0, 1], got {value}")
        self.source: CheckpointSource = resolve_openpifpaf_checkpoint(checkpoint)
        if not self.source.available and not download:
            raise ResourceError(
                f"OpenPifpaf checkpoint {self.source.name!r} is not cached (download disabled)",
                self.source.path,
            )
        path = fetch_openpifpaf_checkpoint(self.source)
        self.device = resolve_device(device)
        self._sha256: str | None = None
        self.long_edge = long_edge
        self.keypoint_threshold = float(keypoint_threshold)
        self.instance_threshold = float(instance_threshold)
        self.checkpoint_path = path

        from mtvideo.compat import import_openpifpaf

        openpifpaf = import_openpifpaf()
        self._openpifpaf = openpifpaf
        self._model = load_checkpoint(path).to(self.device)
        self._decoder = openpifpaf.decoder.factory(self._model.head_metas)
        pose_decoders = [
            d for d in self._decoder.decoders if isinstance(d, openpifpaf.decoder.CifCaf)
        ]
        if not pose_decoders or len(pose_decoders[0].cif_metas[0].keypoints) != N_KEYPOINTS:
            raise InputError(
                "the checkpoint has no 17-keypoint COCO pose heads (CIF + CAF) to decode", path
            )
        self._decoder.decoders = pose_decoders[:1]
        transforms = openpifpaf.transforms
        self._preprocess = transforms.Compose(
            [
                transforms.NormalizeAnnotations(),
                transforms.RescaleAbsolute(long_edge, fast=True) if long_edge else None,
                transforms.CenterPadTight(16),
                transforms.EVAL_TRANSFORM,
            ]
        )
        LOG.info("OpenPifpaf %s loaded from %s on %s", self.source.name, path, self.device)

    def __call__(self, frame_rgb: np.ndarray) -> list[Person]:
        return self.batch([frame_rgb])[0]

    def batch(self, frames: Sequence[np.ndarray]) -> list[list[Person]]:
        """Run frames of equal size through the network together (others one by one)."""
        import PIL.Image
        import torch

        prepared = []
        for frame in frames:
            image = PIL.Image.fromarray(check_frame(frame))
            tensor, _, meta = self._preprocess(image, [], {"dataset_index": len(prepared)})
            prepared.append((tensor, meta))
        results: list[list[Person]] = []
        start = 0
        while start < len(prepared):  # runs of equal tensor size form one batch
            stop = start + 1
            size = prepared[start][0].shape
            while stop < len(prepared) and prepared[stop][0].shape == size:
                stop += 1
            chunk = prepared[start:stop]
            images = torch.stack([tensor for tensor, _ in chunk])
            with _decoder_thresholds(self.keypoint_threshold, self.instance_threshold):
                annotations = self._decoder.batch(self._model, images, device=self.device)
            for anns, (_, meta) in zip(annotations, chunk, strict=True):
                results.append([self._to_person(ann.inverse_transform(meta)) for ann in anns])
            start = stop
        return results

    def _to_person(self, ann: Any) -> Person:
        keypoints = np.array(ann.data, dtype=np.float32)
        keypoints[:, 2] = np.clip(keypoints[:, 2], 0.0, 1.0)
        x, y, w, h = (float(v) for v in ann.bbox())
        return Person(keypoints=keypoints, bbox=(x, y, x + w, y + h), score=float(ann.score))

    def _weights_sha256(self) -> str:
        if self._sha256 is None:
            self._sha256 = file_digest(self.checkpoint_path)
        return self._sha256

    def describe(self) -> dict[str, Any]:
        return {
            "backend": self.name,
            "version": str(self._openpifpaf.__version__),
            "checkpoint": self.source.name,
            "weights": str(self.checkpoint_path),
            "weights_sha256": self._weights_sha256(),
            "device": str(self.device),
            "long_edge": self.long_edge,
            "keypoint_threshold": self.keypoint_threshold,
            "instance_threshold": self.instance_threshold,
        }
