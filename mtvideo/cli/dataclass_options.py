"""Typer options declared once from a frozen settings dataclass.

A command lists one parameter (say ``config: TrackerConfig``) where the options go;
:func:`options_from` puts one option per named field there, typed by the field, defaulting to
the given settings' value, with the help and bounds of its spec, and hands the command the
settings with the given options applied. The option set is then written once, not once per
command, nor once more where the settings are built from it.

A spec may name a nested field (``"field": "camera.hfov_deg"``: settings groups such as
``ProcessSettings``'s) and convert between the option's value and the field's (``parse`` and
``show``, e.g. ``--format csv,parquet`` for a tuple of formats).
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable
from enum import Enum
from typing import Annotated, Any, get_type_hints

import typer

#: the keys of a spec that are not ``typer.Option`` arguments
_OWN_KEYS = ("field", "type", "parse", "show", "decls")


def _field_type(settings: Any, path: str) -> Any:
    """The type hint of the (dotted) field ``path`` of the dataclass instance ``settings``."""
    head, _, rest = path.partition(".")
    if rest:
        return _field_type(getattr(settings, head), rest)
    return get_type_hints(type(settings))[head]


def _field_value(settings: Any, path: str) -> Any:
    for name in path.split("."):
        settings = getattr(settings, name)
    return settings


def _option(name: str, defaults: Any, spec: dict[str, Any]) -> inspect.Parameter:
    path = spec.get("field", name)
    kind = spec.get("type", _field_type(defaults, path))
    default = _field_value(defaults, path)
    if "show" in spec:
        default = spec["show"](default)
    if isinstance(kind, type) and issubclass(kind, Enum):
        default = kind(default)
    arguments = {k: v for k, v in spec.items() if k not in _OWN_KEYS}
    option = typer.Option(*spec.get("decls", ()), **arguments)
    return inspect.Parameter(
        name,
        inspect.Parameter.POSITIONAL_OR_KEYWORD,
        annotation=Annotated[kind, option],
        default=default,
    )


def replace_fields(settings: Any, values: dict[str, Any]) -> Any:
    """``settings`` with the (dotted) fields of ``values`` replaced: each nested group is
    replaced once, in the order of the fields, so its validation runs once and in that order."""
    nested: dict[str, dict[str, Any]] = {}
    own: dict[str, Any] = {}
    for path, value in values.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            own[head] = value
    for f in dataclasses.fields(settings):
        if f.name in nested:
            own[f.name] = replace_fields(getattr(settings, f.name), nested[f.name])
    return dataclasses.replace(settings, **own)


def options_from(
    defaults: Any, specs: dict[str, dict[str, Any]], param: str
) -> Callable[[Callable], Callable]:
    """Replace the command's parameter ``param`` by one option per entry of ``specs`` (in that
    order). A spec holds ``typer.Option`` arguments (``decls`` for its names), ``field`` where the
    field is not the option's name, ``type`` where the option's type is not the field's (e.g. an
    Enum of a str field), and ``parse``/``show`` to convert the option's value to the field's and
    back; the command gets ``defaults`` with the options applied."""
    options = [_option(n, defaults, s) for n, s in specs.items()]

    def decorate(command: Callable) -> Callable:
        signature = inspect.signature(command, eval_str=True)
        if param not in signature.parameters:
            raise TypeError(f"{command.__name__} has no parameter {param!r} for the options")
        params = []
        for p in signature.parameters.values():
            params.extend(options if p.name == param else [p])

        @functools.wraps(command)
        def run(**kwargs: Any) -> Any:
            values = {}
            for name, spec in specs.items():
                value = kwargs.pop(name)
                value = value.value if isinstance(value, Enum) else value
                values[spec.get("field", name)] = spec["parse"](value) if "parse" in spec else value
            return command(**{param: replace_fields(defaults, values)}, **kwargs)

        run.__signature__ = signature.replace(parameters=params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        return run

    return decorate
