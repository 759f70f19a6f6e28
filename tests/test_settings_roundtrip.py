"""``ProcessSettings.as_dict`` → JSON → ``from_dict`` gives the same settings, for every field
(a batch worker receives its settings this way)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from mtvideo.pipeline.fusion import FeetModel
from mtvideo.pipeline.settings import (
    CameraSettings,
    ModelSettings,
    OutputSettings,
    PoseSettings,
    ProcessSettings,
    TrackerSettings,
    ZoneSettings,
)
from mtvideo.tracking.poses import BoxPadding

#: a real zones file: the settings read and check it when they are made
ZONES = Path(__file__).resolve().parents[1] / "examples" / "campus_walk.zones.json"


def _changed() -> ProcessSettings:
    return ProcessSettings(
        pose=PoseSettings("yolo", "w.pt", 960, Path("p.jsonl"), 0.4, runtime="openvino"),
        tracker=TrackerSettings(
            "other", 0.5, False, False, {"max_age": 40}, False, 2.0, BoxPadding(0.2, 0.1, 0.3)
        ),
        camera=CameraSettings(Path("c.json"), False, 1.8, 50.0, 4.0, "10,500,600,480,7.5", False),
        model=ModelSettings(
            Path("m.pt"),
            False,
            0.5,
            3.0,
            FeetModel(0.2, 0.4, 0.1, 0.3, 5.0, 2.0, True, 0.5, 0.9, 0.2, 0.9),
            "cv",
        ),
        output=OutputSettings(Path("out"), ("parquet",), False, True, report=False),
        zones=ZoneSettings(ZONES, bin_s=30.0),
        device="cpu",
        fps=12.0,
        start_s=1.0,
        end_s=3.0,
        analysis_fps=2.0,
        strict_decode=True,
        extra={"note": "x"},
    )


def _leaves(settings: object, prefix: str = "") -> dict[str, object]:
    out = {}
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        if dataclasses.is_dataclass(value):
            out.update(_leaves(value, f"{prefix}{f.name}."))
        else:
            out[prefix + f.name] = value
    return out


def test_the_example_changes_every_field():
    default, changed = _leaves(ProcessSettings()), _leaves(_changed())
    same = [name for name in default if default[name] == changed[name]]
    assert not same, f"give these fields a non-default value here: {same}"


def test_settings_survive_the_json_round_trip():
    settings = _changed()
    back = ProcessSettings.from_dict(json.loads(json.dumps(settings.as_dict())))
    assert back == settings
    assert isinstance(back.pose.checkpoint, str) and isinstance(back.model.checkpoint, Path)
    assert ProcessSettings.from_dict(ProcessSettings().as_dict()) == ProcessSettings()
