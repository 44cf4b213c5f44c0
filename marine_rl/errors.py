"""The one error type that user-facing entry points turn into a one-line message (SPEC Q1)."""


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
