"""The camera file's schema (:class:`CameraFile`) and the one-line errors it gives.

The keys, their shapes and ranges are declared once, here, as a pydantic model; the format itself
is described in :mod:`mtvideo.camera`. :func:`read_camera_file` turns the first problem pydantic
finds into an :class:`~mtvideo.errors.InputError` that names the file and the key, phrased from
the field's own declaration (its ``description`` and ``shape``), so a new key needs no new message.
Keys the schema does not know (``source``, notes, what a newer version writes) are accepted and
ignored, as before the schema.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, get_args

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from mtvideo.errors import InputError

#: the full pose's keys and the simple pose's (the file holds exactly one of the two, complete)
FULL_POSE_KEYS = ("R_world_from_cam", "camera_center_world_m")
SIMPLE_POSE_KEYS = ("height_m", "pitch_deg", "roll_deg")
#: how many coefficients OpenCV's distortion models have
DIST_SIZES = (4, 5, 8, 12, 14)
#: the error type of the schema's own checks: their message is the whole text after the file
_OWN = "camera_file"
#: pydantic's error types for a value that is not a (finite) number
_NOT_A_NUMBER = ("float_type", "float_parsing", "int_type", "int_parsing", "bool_type")


def _whole(value: Any) -> Any:
    """A pixel count written as 768.0 is 768 (as before the schema); 768.5 stays a float and is
    refused by the strict integer."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _flat(value: Any) -> Any:
    """OpenCV writes ``dist`` as one row ([[k1, k2, ...]]): its numbers, in order."""
    while isinstance(value, list) and len(value) == 1 and isinstance(value[0], list):
        value = value[0]
    return value


def _own(message: str) -> PydanticCustomError:
    return PydanticCustomError(_OWN, message)


Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Row3 = tuple[Number, Number, Number]
Matrix33 = tuple[Row3, Row3, Row3]
Pixels = Annotated[int, BeforeValidator(_whole), Field(strict=True, gt=0)]
Spread = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]


class Uncertainty(BaseModel):
    """The spread ``mtvideo calibrate`` writes with a self-calibrated camera."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    pitch_deg_std: Spread | None = Field(None, description="a number >= 0")
    height_m_std: Spread | None = Field(None, description="a number >= 0")
    focal_px_std: Spread | None = Field(None, description="a number >= 0")


class CameraFile(BaseModel):
    """A camera JSON file's content, checked: see :mod:`mtvideo.camera` for what each key means."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    K: Matrix33 = Field(description="an intrinsics matrix", json_schema_extra={"shape": [3, 3]})
    dist: Annotated[tuple[Number, ...], BeforeValidator(_flat)] | None = Field(
        None, description="OpenCV's 4, 5, 8, 12 or 14 distortion coefficients"
    )
    image_size: tuple[Pixels, Pixels] | None = Field(
        None, description="[width, height] in whole pixels > 0", json_schema_extra={"shape": [2]}
    )
    R_world_from_cam: Matrix33 | None = Field(
        None, description="a rotation matrix", json_schema_extra={"shape": [3, 3]}
    )
    camera_center_world_m: tuple[Number, Number, Number] | None = Field(
        None, description="[X, Y, Z] metres", json_schema_extra={"shape": [3]}
    )
    height_m: Number | None = Field(None, description="a number > 0 (metres above the ground)")
    pitch_deg: Number | None = Field(None, description="a number between -90 and 90")
    roll_deg: Number | None = Field(None, description="a number")
    uncertainty: Uncertainty | None = Field(None, description="a JSON object")

    @field_validator(*FULL_POSE_KEYS, *SIMPLE_POSE_KEYS, mode="before")
    @classmethod
    def _given_means_set(cls, value: Any, info: ValidationInfo) -> Any:
        """A pose key written as null is a mistake, not an absent key."""
        if value is None:
            field = cls.model_fields[str(info.field_name)]
            raise _own(f"key {info.field_name!r} must be {field.description}, got null")
        return value

    @field_validator("K")
    @classmethod
    def _intrinsics(cls, K: tuple) -> tuple:
        (fx, _, _), (zero, fy, _), last = K
        if fx <= 0 or fy <= 0 or zero != 0 or tuple(last) != (0, 0, 1):
            raise _own("key 'K' is not an intrinsics matrix [[fx,s,cx],[0,fy,cy],[0,0,1]]")
        return K

    @field_validator("dist")
    @classmethod
    def _dist_size(cls, dist: tuple | None) -> tuple | None:
        if dist is not None and len(dist) not in DIST_SIZES:
            sizes = ", ".join(map(str, DIST_SIZES[:-1])) + f" or {DIST_SIZES[-1]}"
            raise _own(f"key 'dist' must have {sizes} numbers, got {len(dist)}")
        return dist

    @field_validator("R_world_from_cam")
    @classmethod
    def _rotation(cls, R: tuple | None) -> tuple | None:
        m = np.asarray(R, dtype=np.float64)
        if not np.allclose(m @ m.T, np.eye(3), atol=1e-3) or np.linalg.det(m) < 0:
            raise _own("key 'R_world_from_cam' is not a rotation matrix")
        return R

    @field_validator("camera_center_world_m")
    @classmethod
    def _above_ground(cls, C: tuple | None) -> tuple | None:
        if C is not None and C[2] <= 0:  # the ground is Z = 0: rays from below never meet it
            raise _own(
                f"key 'camera_center_world_m' puts the camera at Z = {C[2]:g} m, on or below "
                "the ground (world Z is up, the ground is Z = 0; Z must be > 0)"
            )
        return C

    @field_validator("height_m")
    @classmethod
    def _height(cls, h: float | None) -> float | None:
        if h is not None and h <= 0:
            raise _own(f"key 'height_m' must be > 0 (metres above the ground), got {h:g}")
        return h

    @field_validator("pitch_deg")
    @classmethod
    def _pitch(cls, pitch: float | None) -> float | None:
        if pitch is not None and not -90 < pitch < 90:
            raise _own(f"key 'pitch_deg' must lie between -90 and 90, got {pitch:g}")
        return pitch

    @model_validator(mode="after")
    def _one_complete_pose(self) -> CameraFile:
        """Exactly one pose, complete: a missing pitch made a level camera without a word (and
        distances 2.5x too long), and one of two poses would be ignored."""
        full = [k for k in FULL_POSE_KEYS if k in self.model_fields_set]
        simple = [k for k in SIMPLE_POSE_KEYS if k in self.model_fields_set]
        if full and simple:
            raise _own(
                f"holds both a full pose ({' + '.join(map(repr, full))}) and a simple pose "
                f"({' + '.join(map(repr, simple))}); keep one of them"
            )
        if full:
            for key in FULL_POSE_KEYS:
                if key not in full:
                    raise _own(f"missing key {key!r}")
        elif simple:
            for key in SIMPLE_POSE_KEYS:
                if key not in simple:
                    level = ' (write "{k}": 0 for a level camera)' if key != "height_m" else ""
                    raise _own(
                        f"missing key '{key}': a simple pose needs 'height_m', 'pitch_deg' and "
                        f"'roll_deg'{level.format(k=key)}"
                    )
        else:
            raise _own(
                "missing key 'R_world_from_cam' + 'camera_center_world_m' (full pose) or "
                "'height_m' (simple pose)"
            )
        return self

    @property
    def full_pose(self) -> bool:
        return self.R_world_from_cam is not None


def read_camera_file(path: Path) -> CameraFile:
    """The checked content of the camera file at ``path``; every problem is one
    :class:`InputError` that names the file and the key."""
    if not path.is_file():
        raise InputError("camera file not found", path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"camera file is not valid JSON ({exc})", path) from None
    if not isinstance(data, dict):
        raise InputError("camera file must hold a JSON object", path)
    try:
        return CameraFile.model_validate(data)
    except ValidationError as exc:
        raise InputError(explain(exc, data), path) from None


def explain(exc: ValidationError, data: dict) -> str:
    """The first of pydantic's errors as one line that names the key (dotted for nested ones),
    in the words of the field's declaration."""
    err = exc.errors(include_url=False)[0]
    if err["type"] == _OWN:
        return err["msg"]
    loc = [part for part in err["loc"] if isinstance(part, str)]
    model: type[BaseModel] = CameraFile
    field: FieldInfo | None = None
    value: Any = data
    names: list[str] = []
    for name in loc:  # walk down to the innermost field the error is in
        if field is not None or name not in model.model_fields:
            break
        names.append(name)
        field = model.model_fields[name]
        value = value.get(name) if isinstance(value, dict) else None
        nested = [t for t in (field.annotation, *get_args(field.annotation)) if _is_model(t)]
        if isinstance(value, dict) and nested:
            model, field = nested[0], None
    key = ".".join(names)
    if err["type"] == "missing" and loc == list(err["loc"]):  # not an item of a list
        return f"missing key {key!r}"
    if field is None:  # an error about a whole nested object: pydantic's words
        return f"key {key!r}: {err['msg']}"
    return _field_problem(err, key, field, value)


def _field_problem(err: dict, key: str, field: FieldInfo, value: Any) -> str:
    """What is wrong with the value of one field, from its declared shape and description."""
    extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
    shape = extra.get("shape")
    element = any(isinstance(part, int) for part in err["loc"])
    got = err.get("input")
    number = isinstance(got, int | float) and not isinstance(got, bool)
    if shape is not None and element and err["type"] in _NOT_A_NUMBER and not number:
        return f"key {key!r} must hold numbers"
    if shape is not None and err["type"] == "finite_number":
        return f"key {key!r} holds non-finite numbers"
    if shape is not None and (not element or err["type"] in ("missing", "too_short", "too_long")):
        want = "x".join(map(str, shape))
        return f"key {key!r} must have shape {want}, got {_shape(value)}"
    return f"key {key!r} must be {field.description}, got {_short(value)}"


def _is_model(kind: Any) -> bool:
    return isinstance(kind, type) and issubclass(kind, BaseModel)


def _shape(value: Any) -> str:
    try:
        return str(list(np.asarray(value, dtype=np.float64).shape))
    except (TypeError, ValueError):
        return _short(value)


def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value, ensure_ascii=False, default=str)
    return text if len(text) <= limit else text[: limit - 3] + "..."
