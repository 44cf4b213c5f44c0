"""The one error type that user-facing entry points turn into a one-line message, no traceback."""

import dataclasses


class ConfigError(ValueError):
    """A user-supplied value (config field, CLI argument, file) is missing or out of range.

    The message names the field, the value given and what is allowed, in one line.
    """


def check_range(
    field: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> float:
    """Return ``value`` if it lies in the interval, else raise :class:`ConfigError` naming it."""
    ok_low = low is None or (value >= low if low_inclusive else value > low)
    ok_high = high is None or (value <= high if high_inclusive else value < high)
    if value != value or not (ok_low and ok_high):  # value != value catches NaN
        left = "(-inf" if low is None else f"{'[' if low_inclusive else '('}{low:g}"
        right = "inf)" if high is None else f"{high:g}{']' if high_inclusive else ')'}"
        raise ConfigError(f"{field}={value!r} is out of range: allowed {left}, {right}")
    return value


def check_bools(prefix: str, config) -> None:
    """Raise :class:`ConfigError` for a dataclass field typed ``bool`` that holds anything else
    (``experiment.keep_best=maybe`` arrives as the string ``'maybe'``)."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if f.type in ("bool", bool) and not isinstance(value, bool):
            raise ConfigError(f"{prefix}{f.name}={value!r}: allowed true or false")


def check_fields(data, schema, scenario: str) -> None:
    """Raise :class:`ConfigError` if the mapping ``data`` has a key that is not a field of the
    dataclass ``schema`` of scenario ``scenario``."""
    from dataclasses import fields

    allowed = [f.name for f in fields(schema)]
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(
            f"scenario.{unknown[0]} is not a field of scenario '{scenario}': "
            f"allowed {', '.join(allowed)}"
        )


def check_device(field: str, text: str):
    """``torch.device(text)`` for cpu or an existing CUDA device, else :class:`ConfigError`."""
    import torch

    try:
        device = torch.device(text)
    except RuntimeError:
        raise ConfigError(f"{field}={text!r} is unknown: use cpu or cuda[:i]") from None
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError(f"{field}={text!r}: CUDA is not available on this machine")
        index = 0 if device.index is None else device.index
        if index >= torch.cuda.device_count():
            raise ConfigError(f"{field}={text!r}: only {torch.cuda.device_count()} CUDA device(s)")
        return torch.device("cuda", index)
    if device.type != "cpu":
        raise ConfigError(f"{field}={text!r} is unsupported: use cpu or cuda[:i]")
    return device


def check_output_dir(field: str, out) -> None:
    """Create the directory ``out`` if needed; :class:`ConfigError` if it cannot be written."""
    import os

    if out.exists() and not out.is_dir():
        raise ConfigError(f"{field}={str(out)!r} is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"{field}={str(out)!r} cannot be created: {err.strerror}") from None
    if not os.access(out, os.W_OK):
        raise ConfigError(f"{field}={str(out)!r} is not writable")
