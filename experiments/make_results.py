"""Regenerate RESULTS.md (and its figures) from the committed results under experiments/results/.

    python experiments/make_results.py

Every experiment (X1–X12) has a row. A row with no results file says so instead of a number.
Intervals over training seeds are 95% percentile-bootstrap intervals of the mean (2000 resamples);
with a single seed the row gives that run's 95% Wilson interval over its evaluation episodes.

The prose is ``RESULTS.template.md``: ``str.format`` fields (literal braces doubled) that take
the numbers computed from the results files; the table's ids, paper figures, experiments and
commands are read from it as well. Besides Python's format types a field may end in ``P`` (a
rate in percent, without the sign), ``T`` (the same, trailing zeros dropped), ``M`` (frames in
k or M, to that many significant digits) or ``S`` (a short exponent: ``1e-4``); numbers print a
minus sign (−) and group thousands with a space. A field whose results file is missing reads —.
"""

from __future__ import annotations

import math
import numbers
import re
import string
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace
from typing import ClassVar

import results_fleet as fleet
import results_goals as goals
import results_notes as notes
import results_tables as tables
from results_data import GOALS, LOWE, PAPER, ROOT, UNSOURCED

TEMPLATE = Path(__file__).with_name("RESULTS.template.md")
ROW = re.compile(r"^\| (X\d+) \| ([^|]+) \| ([^|]+) \|", re.M)
COMMAND = re.compile(r"^- \*\*(X\d+)\.\*\* `(.+)`$", re.M)
#: the namespaces of the notes' numbers, each built from its results files
NOTES = {
    "collision": goals.collision_note,
    "four": goals.four_ships_note,
    "x1": notes.x1,
    "x2": notes.x2,
    "x3": notes.x3,
    "x4": notes.x4,
    "x5": notes.x5,
    "x6": notes.x6,
    "x8": notes.x8,
    "x9": notes.x9,
    "x10": notes.x10,
    "x11": notes.x11,
    "x12": notes.x12,
    "carry": notes.x12_carryback,
}


class _Missing:
    """A field whose results file is not there yet; so is any part of it."""

    def __getattr__(self, name: str) -> _Missing:
        return self

    def __getitem__(self, key: object) -> _Missing:
        return self


MISSING = _Missing()


def _points(value: float, spec: str) -> str:
    return format(100 * value, f"{spec}f")


def _trimmed(value: float, spec: str) -> str:
    text = _points(value, spec)
    return text.rstrip("0").rstrip(".") if "." in text else text


def _frames(value: float, spec: str) -> str:
    digits = int(spec.lstrip(".") or 2)
    unit, scale = ("M", 1e6) if value >= 1e6 else ("k", 1e3)
    x = value / scale
    return f"{round(x, digits - 1 - math.floor(math.log10(x))):g}{unit}"


def _short_exponent(value: float, spec: str) -> str:
    mantissa, exponent = format(value, f"{spec}e").split("e")
    return f"{mantissa}e{int(exponent)}"


class _Formatter(string.Formatter):
    """``str.format`` with the template's own format types, signs and missing fields."""

    types: ClassVar = {"P": _points, "T": _trimmed, "M": _frames, "S": _short_exponent}

    def get_value(self, key, args, kwargs):
        return kwargs.get(key, MISSING)

    def format_field(self, value, format_spec: str) -> str:
        if value is MISSING:
            return "—"
        kind = self.types.get(format_spec[-1:])
        text = kind(value, format_spec[:-1]) if kind else format(value, format_spec)
        if isinstance(value, numbers.Number):
            text = text.replace(",", " ")
            text = "−" + text[1:] if text.startswith("-") else text
        return text


def _fields(template: str) -> dict:
    """Everything the template's fields name, computed from the results files."""
    commands = {
        exp: c.replace("{{", "{").replace("}}", "}") for exp, c in COMMAND.findall(template)
    }
    meta = {exp: (fig, what, commands[exp]) for exp, fig, what in ROW.findall(template)}
    ours, figure = tables.cells(meta)
    measured, met = goals.cells()
    fleet_ours, fleet_figure = fleet.cells()
    fields = {
        "ours": ours,
        "figure": figure,
        "fleet": fleet_ours,
        "fleet_figure": fleet_figure,
        "measured": defaultdict(lambda: MISSING, measured),
        "met": defaultdict(lambda: MISSING, met),
        "paper": SimpleNamespace(**PAPER),
        "lowe": SimpleNamespace(**LOWE),
        "goal": SimpleNamespace(**GOALS, collision_bar=1 - GOALS["collision_rate"]),
        "unsourced": SimpleNamespace(**UNSOURCED),
    }
    for name, build in NOTES.items():
        try:
            fields[name] = build()
        except FileNotFoundError:  # not run yet: the note's numbers read —
            pass
    return fields


def main() -> int:
    template = TEMPLATE.read_text()
    text = _Formatter().vformat(template, (), _fields(template))
    (ROOT / "RESULTS.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
