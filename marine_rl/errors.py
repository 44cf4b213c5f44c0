"""The one error type that user-facing entry points turn into a one-line message, no traceback."""

import os
import tempfile
from pathlib import Path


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


def check_writable(field: str, out, create: bool = False) -> None:
    """:class:`ConfigError` unless the directory ``out`` can be written: a probe directory is
    made and removed in it (``create``: after making ``out``) or, without ``create``, in its
    nearest existing ancestor, so nothing is left behind. Permissions alone do not tell (root,
    read-only or virtual file systems such as /proc)."""
    out = Path(out).absolute()
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{field}={str(out)!r} is not a directory")
    try:
        if create:
            out.mkdir(parents=True, exist_ok=True)
        ancestor = next(p for p in (out, *out.parents) if p.exists())
        if not ancestor.is_dir():
            raise ConfigError(
                f"{field}={str(out)!r} cannot be created: {str(ancestor)!r} is a file"
            )
        os.rmdir(tempfile.mkdtemp(prefix=".marine_rl_probe_", dir=ancestor))
    except OSError as err:
        raise ConfigError(f"{field}={str(out)!r} cannot be created: {err.strerror}") from None


def check_output_dir(field: str, out) -> None:
    """Create the directory ``out`` if needed; :class:`ConfigError` if it cannot be written."""
    check_writable(field, out, create=True)
