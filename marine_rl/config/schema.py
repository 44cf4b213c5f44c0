"""Config schemas as dataclasses whose fields declare their own type and range.

``param(default, low, high, choices=…)`` declares a field; :func:`validate` checks every field
of a dataclass instance against its annotation (``int``, ``float``, ``bool``, ``str``,
``list[int]``, ``X | None``) and its declared range, then runs the instance's ``check`` method for
rules that tie fields together. This is the one place field checks live: Hydra's composed
configs, Python callers and checkpoints all go through it (errors: :class:`ConfigError`, one line
that names the field, the value and what is allowed).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Sequence
from typing import Any

from marine_rl.errors import ConfigError, check_range


def param(
    default: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    choices: Sequence[str] | None = None,
) -> Any:
    """A dataclass field with its default and allowed range ``[low, high]`` or ``choices``."""
    meta = {"low": low, "high": high, "low_open": low_open, "high_open": high_open}
    meta["choices"] = tuple(choices) if choices is not None else None
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp)).replace("NoneType", "null")


def _check_type(name: str, value: Any, tp: Any) -> None:
    args = typing.get_args(tp)
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        if value is None and type(None) in args:
            return
        inner = [a for a in args if a is not type(None)]
        return _check_type(name, value, inner[0])
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={value!r}: allowed true or false")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}={value!r} must be an integer")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name}={value!r} must be a number")
        if not math.isfinite(value):
            raise ConfigError(f"{name}={value!r} must be a finite number")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={value!r} must be a string")
    elif typing.get_origin(tp) is list:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{name}={value!r} must be a list of {_type_name(args[0])}")
        for i, item in enumerate(value):
            _check_type(f"{name}[{i}]", item, args[0])


def _wants_int(tp: Any) -> bool:
    return tp is int or int in typing.get_args(tp)


def validate(config: Any, prefix: str = "") -> Any:
    """Check every field of the dataclass ``config`` (type, range, choices), then its ``check``.

    An integer-valued float in an integer field (``2e5``) becomes that integer.

    ``prefix`` (e.g. ``"scenario."``) is put before field names in messages. Returns ``config``.
    """
    hints = typing.get_type_hints(type(config))
    for f in dataclasses.fields(config):
        name, value, meta = f"{prefix}{f.name}", getattr(config, f.name), f.metadata
        if _wants_int(hints[f.name]) and isinstance(value, float) and value.is_integer():
            value = int(value)  # experiment.frames=2e5
            setattr(config, f.name, value)
        _check_type(name, value, hints[f.name])
        if value is None or not meta:
            continue
        for item in value if isinstance(value, list | tuple) else [value]:
            if meta["choices"] is not None and item not in meta["choices"]:
                raise ConfigError(
                    f"{name}={value!r} is unknown: choose one of {', '.join(meta['choices'])}"
                )
            if meta["low"] is not None or meta["high"] is not None:
                check_range(
                    name,
                    item,
                    meta["low"],
                    meta["high"],
                    low_inclusive=not meta["low_open"],
                    high_inclusive=not meta["high_open"],
                )
    check = getattr(config, "check", None)
    if check is not None:
        check(prefix)
    return config


def from_mapping(schema: type, data: dict[str, Any], prefix: str) -> Any:
    """``schema(**data)`` validated; an unknown key names the allowed fields."""
    allowed = [f.name for f in dataclasses.fields(schema)]
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]} is not a field of {prefix.rstrip('.') or schema.__name__}: "
            f"allowed {', '.join(allowed)}"
        )
    return validate(schema(**data), prefix)
