"""The network input shape PyTorch's letterbox gives a frame, so a compiled model is not square.

Ultralytics scales a frame so its long edge fits ``imgsz`` and, for a PyTorch model, pads each
side only up to the next multiple of the stride. A compiled model has a fixed input, so it is
exported at exactly that shape: a 768×576 frame at imgsz 1280 runs at 1280×960, not 1280×1280,
and gets the same pixels as the PyTorch path.
"""

from __future__ import annotations

import math

#: YOLO11's largest stride: the input's sides must be multiples of it
STRIDE = 32


def letterbox_shape(height: int, width: int, imgsz: int, stride: int = STRIDE) -> tuple[int, int]:
    """(height, width) of the network input for a ``height``×``width`` frame at ``imgsz``.

    ``imgsz`` is first rounded up to the stride, as Ultralytics' ``check_imgsz`` does.
    """
    if height < 1 or width < 1:
        raise ValueError(f"frame size must be positive, got {width}x{height}")
    size = math.ceil(imgsz / stride) * stride
    ratio = min(size / height, size / width)
    new_h, new_w = round(height * ratio), round(width * ratio)
    pad_h, pad_w = (size - new_h) % stride, (size - new_w) % stride
    return new_h + pad_h, new_w + pad_w
