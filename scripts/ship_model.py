"""Store a trained checkpoint as the package's shipped weights (float16, with provenance).

    python scripts/ship_model.py RUNS/MT.pt [--backend-localizer yolo=RUNS/LK.pt]
        [--out mtvideo/weights/monotransmotion.pt]

``--backend-localizer NAME=CKPT`` stores CKPT's localizer as the one for keypoints of pose
backend NAME (``backend_localizers`` in mtvideo/model/checkpoint.py), beside the default.

The weights are stored in float16 (half the size; the modules stay float32 when loaded, and the
metrics in docs/model_card.md are computed from this very file).
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import torch

from mtvideo.io_utils import atomic_path

REPO = Path(__file__).resolve().parents[1]


def scrub(value):
    """The provenance with every absolute path cut to its last two parts: the shipped file must
    not name folders of the machine it was trained on."""
    if isinstance(value, dict):
        return {k: scrub(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(scrub(v) for v in value)
    if isinstance(value, str) and "/" in value:
        words = []
        for word in value.split(" "):
            if word.startswith("/") or word.startswith("~"):
                word = "/".join(Path(word).parts[-2:])
            words.append(word)
        return " ".join(words)
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument(
        "--out", type=Path, default=REPO / "mtvideo" / "weights" / "monotransmotion.pt"
    )
    parser.add_argument(
        "--backend-localizer",
        action="append",
        default=[],
        metavar="NAME=CKPT",
        help="also store CKPT's localizer as the one for pose backend NAME (repeatable)",
    )
    args = parser.parse_args()
    payload = torch.load(args.checkpoint, map_location="cpu", weights_only=True)
    weights = ("localizer", "predictor", "backend_localizers")
    payload = {k: v if k in weights else scrub(v) for k, v in payload.items()}
    extra = dict(payload.get("backend_localizers") or {})
    sources = {}
    for item in args.backend_localizer:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            parser.error(f"--backend-localizer {item!r}: expected NAME=CKPT")
        other = torch.load(path, map_location="cpu", weights_only=True)
        extra[name] = {**other["localizer"], "history": other.get("history", [])}
        sources[name] = {
            "file": Path(path).name,
            "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
        }
    if extra:
        payload["backend_localizers"] = extra
    parts = [payload[p] for p in ("localizer", "predictor")] + list(extra.values())
    for spec in parts:
        for k in [k for k in spec if k != "state_dict"]:
            spec[k] = scrub(spec[k])
        # clone: a half() view can keep a larger storage alive and double the file
        spec["state_dict"] = {
            k: (v.half() if v.is_floating_point() else v).clone()
            for k, v in spec["state_dict"].items()
        }
    payload["shipped_from"] = {
        "file": args.checkpoint.name,
        "sha256": hashlib.sha256(args.checkpoint.read_bytes()).hexdigest(),
        "storage": "float16",
        **({"backend_localizers": sources} if sources else {}),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        torch.save(payload, tmp)
    size = args.out.stat().st_size / 1e6
    print(f"wrote {args.out} ({size:.1f} MB)")


if __name__ == "__main__":
    main()
