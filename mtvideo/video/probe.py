"""What a video file holds: container, codec, size, frame rate as stored and as measured."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import av
import numpy as np

from mtvideo.errors import InputError
from mtvideo.video._av import frame_rotation, open_container


@dataclass(frozen=True)
class VideoInfo:
    """Metadata of a video file's first video stream.

    ``fps_stored`` is what the header says; ``fps_measured`` is derived from the packets'
    presentation timestamps (median spacing), which exposes files whose header is wrong. Width and
    height are those of the stored (unrotated) picture; ``rotation`` is the counter-clockwise
    rotation in degrees (from the display matrix) that the reader applies to make frames upright.
    """

    path: str
    container: str
    codec: str
    width: int
    height: int
    fps_stored: float
    fps_measured: float | None
    frame_count: int
    duration_s: float
    rotation: int
    pixel_format: str
    bit_rate: int | None
    size_bytes: int

    @property
    def display_size(self) -> tuple[int, int]:
        """(width, height) of the frames the reader yields (after rotation)."""
        if self.rotation in (90, 270):
            return self.height, self.width
        return self.width, self.height

    def as_dict(self) -> dict:
        return asdict(self)


def probe_video(path: str | Path) -> VideoInfo:
    """Read the header and demux every packet (no decoding) to count frames and timestamps.

    Raises :class:`InputError` for a missing, empty, non-video or truncated file.
    """
    path = Path(path)
    with open_container(path) as container:
        stream = container.streams.video[0]
        codec = stream.codec_context
        declared = int(stream.frames or 0)
        pts: list[int] = []
        try:
            for packet in container.demux(stream):
                if packet.size == 0 or packet.pts is None:
                    continue
                if packet.is_corrupt:
                    raise _corrupt_packet_error(path, packet, stream, len(pts), declared)
                pts.append(packet.pts)
        except av.FFmpegError as exc:
            raise InputError(f"damaged or truncated video ({exc})", path) from None
        if not pts:
            raise InputError("video stream holds no frames", path)
        if declared and len(pts) < declared:
            raise InputError(
                f"truncated video: header declares {declared} frames, only {len(pts)} present",
                path,
            )
        rotation = _first_frame_rotation(container, stream)
        time_base = float(stream.time_base)
        stamps = np.sort(np.asarray(pts, dtype=np.float64)) * time_base
        steps = np.diff(stamps)
        steps = steps[steps > 0]
        fps_measured = float(1.0 / np.median(steps)) if steps.size else None
        rate = stream.average_rate or stream.base_rate or stream.guessed_rate
        fps_stored = float(rate) if rate else (fps_measured or 0.0)
        if stream.duration is not None:
            duration = float(stream.duration * stream.time_base)
        elif container.duration is not None:
            duration = container.duration / 1_000_000
        else:
            duration = float(stamps[-1] - stamps[0]) + (1.0 / fps_stored if fps_stored else 0.0)
        return VideoInfo(
            path=str(path),
            container=container.format.name,
            codec=codec.name,
            width=int(codec.width),
            height=int(codec.height),
            fps_stored=fps_stored,
            fps_measured=fps_measured,
            frame_count=len(pts),
            duration_s=duration,
            rotation=rotation,
            pixel_format=str(codec.pix_fmt),
            bit_rate=int(container.bit_rate) if container.bit_rate else None,
            size_bytes=path.stat().st_size,
        )


def _corrupt_packet_error(path: Path, packet, stream, good: int, declared: int) -> InputError:
    """A packet FFmpeg flags as corrupt: "truncated" when it is the one the file's end cuts off
    (an MP4 with its index first, copied or recorded only in part), else "damaged"."""
    at = f"{float(packet.pts * stream.time_base):.2f} s"
    if packet.pos is not None and packet.pos + packet.size >= path.stat().st_size:
        of = f" of {declared}" if declared else ""
        return InputError(
            f"truncated video: the file ends inside frame {good + 1}{of} (at {at}); "
            "was it cut short while copying or recording?",
            path,
        )
    return InputError(f"damaged video: corrupt data in frame {good + 1} (at {at})", path)


def _first_frame_rotation(container: av.container.InputContainer, stream) -> int:
    """Rotation of the first decodable frame (the display matrix rides on frames in PyAV)."""
    try:
        container.seek(0, stream=stream)
        for frame in container.decode(stream):
            return frame_rotation(frame)
    except av.FFmpegError:
        return 0
    return 0
