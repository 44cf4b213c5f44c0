"""Explicit scenarios: ships listed case by case in a YAML file instead of drawn by the sampler.

A scenario file (format: docs/scenarios.md, "Scenario files") names its units and lists cases;
each case lists its ships with start position, heading, speed, goal, role and whether it talks:

    name: imazu
    units: ship_lengths        # or metres: positions, goals and meeting points
    heading_jitter_deg: 0.0    # learned ships start at heading ± this (uniform); 0: exact
    max_steps: 60              # control steps per episode (optional; the scenario's otherwise)
    cases:
      - name: "1"
        meeting_point: [0, 0]  # where the courses meet (optional; the origin)
        ships:
          - {position: [-10, 0], heading_deg: 0, speed: 1.0, goal: [5, 0]}
          - {position: [10, 0], heading_deg: 180, speed: 1.0, goal: [-5, 0], role: hold}

Coordinates are earth-frame (x north, y east), headings nautical (0° north, clockwise), speeds
fractions of the hull's cruise speed (a scripted ship keeps the revolutions of that speed; a
learned ship's revolutions are limited to that fraction of the maximum, as the sampler's
overtaken ship). Roles: ``learned`` (the policy steers it), ``hold`` (holds course and
revolutions), ``pid`` (sails to its goal with the PID baseline's rudder law). ``talks`` (default
true): whether the others hear its messages. Every case needs a learned ship.

A name without a path resolves to ``conf/scenarios/<name>.yaml`` (the shipped files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml

from marine_rl.errors import ConfigError
from marine_rl.resources import CONF_DIR

#: Role name -> code in the env's ``scripted`` field.
ROLES = {"learned": 0, "hold": 1, "pid": 2}
UNITS = ("metres", "ship_lengths")
#: Overrides of every ship's role but the first one's (the own ship): ``scenario.file_targets``.
TARGET_MODES = ("file", "learned", "hold")
_SHIP_KEYS = {"position", "heading_deg", "speed", "goal", "role", "talks"}


@dataclass(frozen=True)
class ShipSpec:
    """One ship of a case, in the file's units (module docstring)."""

    position: tuple[float, float]
    heading_deg: float
    speed: float
    goal: tuple[float, float]
    role: str = "learned"
    talks: bool = True


@dataclass(frozen=True)
class Case:
    """One traffic situation: its ships and the point where their courses meet."""

    name: str
    ships: tuple[ShipSpec, ...]
    meeting_point: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class ScenarioFile:
    """A parsed scenario file (module docstring)."""

    name: str
    units: str
    cases: tuple[Case, ...]
    heading_jitter_deg: float = 0.0
    source: str = ""
    max_steps: int | None = None  # the episode length it needs; None: the scenario's

    def sizes(self) -> list[int]:
        """The fleet sizes of the cases, ascending, each once."""
        return sorted({len(case.ships) for case in self.cases})

    def with_targets(self, mode: str) -> ScenarioFile:
        """The cases with every ship but the first re-roled (``TARGET_MODES``): ``learned``
        (every ship steered by the policy), ``hold`` (the targets hold course and stay
        silent); ``file`` keeps the file's roles."""
        if mode == "file":
            return self
        talks = mode == "learned"
        cases = tuple(
            Case(
                c.name,
                (c.ships[0], *(_replace(s, role=mode, talks=talks) for s in c.ships[1:])),
                c.meeting_point,
            )
            for c in self.cases
        )
        return ScenarioFile(
            self.name, self.units, cases, self.heading_jitter_deg, self.source, self.max_steps
        )


def _replace(ship: ShipSpec, **changes: Any) -> ShipSpec:
    return ShipSpec(**{**ship.__dict__, **changes})


def resolve_path(name_or_path: str) -> Path:
    """The file of ``scenario.file``: a path, or the name of a shipped file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ConfigError(f"scenario.file={name_or_path!r}: no such file")
        return path
    shipped = CONF_DIR / "scenarios" / f"{name_or_path}.yaml"
    if not shipped.is_file():
        known = sorted(p.stem for p in (CONF_DIR / "scenarios").glob("*.yaml"))
        raise ConfigError(
            f"scenario.file={name_or_path!r} is unknown: choose one of {', '.join(known)} "
            "or give a path to a .yaml file"
        )
    return shipped


def _pair(where: str, value: Any) -> tuple[float, float]:
    if not (isinstance(value, list | tuple) and len(value) == 2):
        raise ConfigError(f"{where}={value!r}: allowed a list of two numbers [x north, y east]")
    return (_number(f"{where}[0]", value[0]), _number(f"{where}[1]", value[1]))


def _number(where: str, value: Any, low: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}={value!r} must be a finite number")
    if low is not None and value <= low:
        raise ConfigError(f"{where}={value!r} is out of range: allowed ({low:g}, inf)")
    return float(value)


def _ship(where: str, raw: Any) -> ShipSpec:
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}={raw!r}: allowed a mapping of {', '.join(sorted(_SHIP_KEYS))}")
    unknown = set(raw) - _SHIP_KEYS
    if unknown:
        raise ConfigError(
            f"{where}.{sorted(unknown)[0]} is not a ship field: allowed "
            + ", ".join(sorted(_SHIP_KEYS))
        )
    for key in ("position", "heading_deg", "goal"):
        if key not in raw:
            raise ConfigError(f"{where}.{key} is missing")
    role = raw.get("role", "learned")
    if role not in ROLES:
        raise ConfigError(f"{where}.role={role!r}: allowed {', '.join(ROLES)}")
    talks = raw.get("talks", True)
    if not isinstance(talks, bool):
        raise ConfigError(f"{where}.talks={talks!r}: allowed true or false")
    return ShipSpec(
        position=_pair(f"{where}.position", raw["position"]),
        heading_deg=_number(f"{where}.heading_deg", raw["heading_deg"]),
        speed=_number(f"{where}.speed", raw.get("speed", 1.0), low=0.0),
        goal=_pair(f"{where}.goal", raw["goal"]),
        role=role,
        talks=talks,
    )


def parse_scenario_file(data: Any, where: str = "scenario.file") -> ScenarioFile:
    """A :class:`ScenarioFile` from the YAML's mapping; :class:`ConfigError` names what is
    wrong (``where`` prefixes every field)."""
    if not isinstance(data, dict) or not isinstance(data.get("cases"), list) or not data["cases"]:
        raise ConfigError(f"{where}: allowed a mapping with a non-empty list 'cases'")
    units = data.get("units", "metres")
    if units not in UNITS:
        raise ConfigError(f"{where}.units={units!r}: allowed {', '.join(UNITS)}")
    jitter = _number(f"{where}.heading_jitter_deg", data.get("heading_jitter_deg", 0.0))
    if not 0.0 <= jitter <= 45.0:
        raise ConfigError(f"{where}.heading_jitter_deg={jitter!r} is out of range: allowed [0, 45]")
    max_steps = data.get("max_steps")
    if max_steps is not None and (
        isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1
    ):
        raise ConfigError(f"{where}.max_steps={max_steps!r}: allowed an integer >= 1")
    cases, names = [], set()
    for i, raw in enumerate(data["cases"]):
        at = f"{where}.cases[{i}]"
        if not isinstance(raw, dict) or not isinstance(raw.get("ships"), list):
            raise ConfigError(f"{at}: allowed a mapping with a list 'ships'")
        name = str(raw.get("name", i + 1))
        if name in names:
            raise ConfigError(f"{at}.name={name!r} repeats an earlier case's name")
        names.add(name)
        ships = tuple(_ship(f"{at}.ships[{j}]", s) for j, s in enumerate(raw["ships"]))
        if len(ships) < 2:
            raise ConfigError(f"{at}.ships has {len(ships)} ship(s): allowed at least 2")
        if not any(s.role == "learned" for s in ships):
            raise ConfigError(f"{at}.ships: allowed at least one ship with role learned")
        point = _pair(f"{at}.meeting_point", raw.get("meeting_point", [0.0, 0.0]))
        cases.append(Case(name, ships, point))
    return ScenarioFile(
        name=str(data.get("name", "scenario")),
        units=units,
        cases=tuple(cases),
        heading_jitter_deg=jitter,
        source=str(data.get("source", "")),
        max_steps=max_steps,
    )


def load_scenario_file(name_or_path: str) -> ScenarioFile:
    """Read and check ``scenario.file`` (a shipped name or a path)."""
    path = resolve_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"scenario.file={name_or_path!r} is not valid YAML: {err}") from None
    return parse_scenario_file(data, f"scenario.file[{path.name}]")


def case_tensors(
    scenario: ScenarioFile,
    n_ships: int,
    length: float,
    cruise_speed: float,
    device: torch.device | str = "cpu",
    dtype: torch.dtype = torch.float32,
) -> tuple[list[str], dict[str, torch.Tensor]]:
    """The cases of ``n_ships`` ships as tensors, SI units (m, rad, m/s), ``[C, n, ...]``:
    position, heading, speed, rev_fraction, goal, scripted (role code), talks; meeting_point
    ``[C, 2]``. ``length``: the hull's L [m] (files in ship lengths); returns (names, tensors)."""
    cases = [c for c in scenario.cases if len(c.ships) == n_ships]
    if not cases:
        raise ConfigError(
            f"scenario.file={scenario.name!r} has no case of scenario.n_ships={n_ships} ships: "
            f"its cases have {', '.join(map(str, scenario.sizes()))}"
        )
    unit = length if scenario.units == "ship_lengths" else 1.0

    def tensor(rows: list, scale: float = 1.0, kind: torch.dtype = dtype) -> torch.Tensor:
        return torch.tensor(rows, dtype=torch.float64).mul(scale).to(device=device, dtype=kind)

    ships = [c.ships for c in cases]
    ratio = tensor([[s.speed for s in row] for row in ships])
    return [c.name for c in cases], {
        "position": tensor([[s.position for s in row] for row in ships], unit),
        "heading": tensor([[math.radians(s.heading_deg) for s in row] for row in ships]),
        "speed": ratio * cruise_speed,
        "rev_fraction": ratio,
        "goal": tensor([[s.goal for s in row] for row in ships], unit),
        "scripted": tensor([[ROLES[s.role] for s in row] for row in ships], kind=torch.long),
        "talks": tensor([[s.talks for s in row] for row in ships], kind=torch.bool),
        "meeting_point": tensor([c.meeting_point for c in cases], unit),
    }
