"""Typer options declared once from a frozen settings dataclass.

A command lists one parameter (say ``config: TrackerConfig``) where the options go;
:func:`options_from` puts one option per named field there, typed by the field, defaulting to
the given settings' value, with the help and bounds of its spec, and hands the command the
settings with the given options applied. The option set is then written once, not once per
command, nor once more where the settings are built from it.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable
from enum import Enum
from typing import Annotated, Any, get_type_hints

import typer


def _option(name: str, field_type: Any, default: Any, spec: dict[str, Any]) -> inspect.Parameter:
    spec = dict(spec)
    kind = spec.pop("type", field_type)
    if isinstance(kind, type) and issubclass(kind, Enum):
        default = kind(default)
    return inspect.Parameter(
        name,
        inspect.Parameter.POSITIONAL_OR_KEYWORD,
        annotation=Annotated[kind, typer.Option(**spec)],
        default=default,
    )


def options_from(
    defaults: Any, specs: dict[str, dict[str, Any]], param: str
) -> Callable[[Callable], Callable]:
    """Replace the command's parameter ``param`` by one option per field named in ``specs``
    (in that order; a spec holds ``typer.Option`` arguments, and ``type`` where the option's type
    is not the field's, e.g. an Enum of a str field); the command gets ``defaults`` with them."""
    types = get_type_hints(type(defaults))
    options = [_option(n, types[n], getattr(defaults, n), s) for n, s in specs.items()]

    def decorate(command: Callable) -> Callable:
        signature = inspect.signature(command, eval_str=True)
        if param not in signature.parameters:
            raise TypeError(f"{command.__name__} has no parameter {param!r} for the options")
        params = []
        for p in signature.parameters.values():
            params.extend(options if p.name == param else [p])

        @functools.wraps(command)
        def run(**kwargs: Any) -> Any:
            values = {n: kwargs.pop(n) for n in specs}
            values = {n: v.value if isinstance(v, Enum) else v for n, v in values.items()}
            return command(**{param: dataclasses.replace(defaults, **values)}, **kwargs)

        run.__signature__ = signature.replace(parameters=params)  # type: ignore[attr-defined]
        run.__annotations__ = {p.name: p.annotation for p in params}
        return run

    return decorate
