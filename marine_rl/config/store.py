"""Hydra's side of the configs: the schemas in the ConfigStore, composition, one error path.

Importing this module registers ``config_schema`` (the root: ``seed``, ``device``,
``experiment``) and, per group, ``<name>_schema`` for every registered scenario and algorithm
and ``channel_schema``; the YAML files in ``conf/`` name them in their ``defaults`` lists, so
Hydra type-checks every override at composition. :func:`compose_run` composes and validates the
way ``train`` does; :func:`one_line` turns Hydra's and OmegaConf's errors into the one-line
messages of :class:`~marine_rl.errors.ConfigError`.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from hydra import compose as hydra_compose
from hydra import initialize_config_module
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException, ValidationError

from marine_rl.config.channel import ChannelConfig
from marine_rl.config.registry import ALGORITHMS, SCENARIOS
from marine_rl.config.run import EvaluateConfig, ExperimentConfig, RunConfig, build_run_config
from marine_rl.errors import ConfigError, check_writable
from marine_rl.resources import choices

CONF_MODULE = "marine_rl.conf"
GROUPS = ("scenario", "algo", "channel", "experiment")


@dataclass
class RootConfig:
    """``conf/config.yaml``: the run's seed and device, and its experiment settings."""

    seed: int = 0
    device: str = "cpu"
    experiment: ExperimentConfig = field(default_factory=ExperimentConfig)
    scenario: Any = None
    algo: Any = None
    channel: Any = None


def register_configs() -> None:
    """Put every schema in Hydra's ConfigStore (idempotent)."""
    store = ConfigStore.instance()
    store.store(name="config_schema", node=RootConfig)
    store.store(name="evaluate_schema", node=EvaluateConfig)
    store.store(group="channel", name="channel_schema", node=ChannelConfig)
    for entry in SCENARIOS.values():
        store.store(group="scenario", name=f"{entry.name}_schema", node=entry.config)
    for entry in ALGORITHMS.values():
        store.store(group="algo", name=f"{entry.name}_schema", node=entry.config)


#: OmegaConf's wording of a failed conversion -> the schema's (:func:`~marine_rl.config.schema.
#: validate`), so a wrong type reads the same on the command line as from Python.
_TYPE_ERRORS = (
    ("is not a valid bool", ": allowed true or false"),
    ("could not be converted to Integer", " must be an integer"),
    ("could not be converted to Float", " must be a number"),
)


def one_line(err: Exception) -> str:
    """A one-line message for a Hydra / OmegaConf composition error."""
    cause = err
    while cause.__cause__ is not None and not isinstance(cause, OmegaConfBaseException):
        cause = cause.__cause__
    key = getattr(cause, "full_key", None)
    text = str(cause).strip().splitlines()[0] if str(cause).strip() else type(cause).__name__
    if key and isinstance(cause, ValidationError):
        for omegaconf_words, ours in _TYPE_ERRORS:
            if omegaconf_words in text:
                return f"{key}={cause.value!r}{ours}"
    return f"{key}: {text}" if key and key not in text else text


def check_groups(overrides: Sequence[str]) -> None:
    """One-line errors for group overrides Hydra would answer with a traceback."""
    for arg in overrides:
        if arg.startswith("-") or "=" not in arg:
            continue
        key, value = arg.split("=", 1)
        bare = key.lstrip("+~")
        if bare not in GROUPS:
            continue
        if not key.startswith("+") and bare != "experiment":
            raise ConfigError(
                f"{arg}: write +{bare}={value} (the {bare} group is added, not overridden)"
            )
        if bare == "experiment" and not key.startswith("+"):
            continue
        for name in value.split(","):
            if name not in choices(bare):
                raise ConfigError(
                    f"{bare}={name!r} is unknown: choose one of {', '.join(choices(bare))}"
                )


def _fields_of(overrides: Sequence[str], kind: type, root: type) -> set[str]:
    """``group.field`` of every field of type ``kind`` in the schemas the overrides choose."""
    chosen = {"experiment": ExperimentConfig, "": root}
    for o in overrides:
        key, _, value = o.partition("=")
        group = key.lstrip("+~")
        if group == "scenario" and value in SCENARIOS:
            chosen["scenario"] = SCENARIOS[value].config
        elif group == "algo" and value in ALGORITHMS:
            chosen["algo"] = ALGORITHMS[value].config
    out = set()
    for group, schema in chosen.items():
        for name, tp in typing.get_type_hints(schema).items():
            if tp is kind or kind in typing.get_args(tp):
                out.add(f"{group}.{name}".lstrip("."))
    return out


def _as_int(value: str) -> str:
    """``2e5`` / ``1.0e6`` / comma lists of them as integer literals; anything else unchanged."""
    parts = value.split(",")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        return value
    if all(math.isfinite(x) and x.is_integer() for x in numbers):
        return ",".join(str(int(x)) for x in numbers)
    return value


def normalize_overrides(
    overrides: Sequence[str], output_key: str, root: type = RootConfig
) -> list[str]:
    """Command-line overrides as Hydra should get them, meaning unchanged:

    - ``+group.field=v`` as ``++group.field=v`` (sets a schema field, which Hydra's ``+`` would
      refuse to add, or adds a new key);
    - an integer field given as ``2e5`` or ``100000.0`` as ``200000`` / ``100000``; a boolean
      field takes ``true`` or ``false`` only (not Hydra's ``yes``, ``1``, ``on``);
    - ``<output_key>=DIR`` also as ``hydra.run.dir=DIR`` (Hydra's own files go there too, not
      into ``outputs/``), unless ``hydra.run.dir`` is given or it is a sweep;
    - ``-m`` / ``--multirun`` anywhere, first (Hydra's argparse wants it before the overrides).
    """
    ints, bools = _fields_of(overrides, int, root), _fields_of(overrides, bool, root)
    out = []
    for o in overrides:
        key, sep, value = o.partition("=")
        if sep and o.startswith("+") and not o.startswith("++") and "." in key:
            key = "+" + key
        if sep and key.lstrip("+~") in ints:
            value = _as_int(value)
        if sep and key.lstrip("+~") in bools and value.lower() not in ("true", "false"):
            raise ConfigError(f"{key.lstrip('+~')}={value!r}: allowed true or false")
        out.append(f"{key}{sep}{value}" if sep else o)
    given = {o.partition("=")[0].lstrip("+~"): o.partition("=")[2] for o in out if "=" in o}
    sweep = any(a in ("-m", "--multirun") for a in out)
    if sweep:  # Hydra's argparse wants the flag before the overrides
        out = ["--multirun", *(a for a in out if a not in ("-m", "--multirun"))]
    if given.get(output_key) and "hydra.run.dir" not in given and not sweep:
        out.append(f"hydra.run.dir={given[output_key]}")
    return out


def check_writable_target(overrides: Sequence[str], output_key: str) -> None:
    """The output directory a command line names (``<output_key>`` or ``hydra.run.dir`` /
    ``hydra.sweep.dir``) must be creatable: its nearest existing ancestor a writable directory."""
    for o in overrides:
        key, _, value = o.partition("=")
        if key.lstrip("+~") not in (output_key, "hydra.run.dir", "hydra.sweep.dir") or not value:
            continue
        if "${" not in value:  # an interpolated path is Hydra's to resolve
            check_writable(key.lstrip("+~"), value)


def job_overrides(overrides: Sequence[str]) -> list[list[str]]:
    """The override lists of the jobs a (multi)run starts, enough to validate every value once.

    Each sweep value is tried once, with the first value of every other sweep (not the whole
    product: field checks are per value). Hydra's own overrides (``hydra.*``, ``hydra/…``) are
    left to Hydra.
    """
    kept = [o for o in overrides if not o.lstrip("+~").startswith("hydra")]
    try:
        parsed = OverridesParser.create().parse_overrides(kept)
    except HydraException as err:
        raise ConfigError(one_line(err)) from None
    sweeps = []
    for o in parsed:
        if o.is_sweep_override():
            try:
                values = list(o.sweep_string_iterator())
            except HydraException:  # interval / tagged sweeps: the sweeper samples them
                values = []
            sweeps.append((o.input_line.split("=", 1)[0], values))
    plain = [o.input_line for o in parsed if not o.is_sweep_override()]
    first = [f"{k}={v[0]}" for k, v in sweeps if v]
    jobs = [plain + first]
    for key, values in sweeps:
        others = [f"{k}={v[0]}" for k, v in sweeps if v and k != key]
        jobs += [[*plain, *others, f"{key}={value}"] for value in values[1:]]
    return jobs


def compose(config_name: str, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """``conf/<config_name>.yaml`` composed with ``overrides`` as a plain dict; Hydra's and
    OmegaConf's errors (unknown keys, wrong types) as :class:`ConfigError`."""
    return compose_jobs(config_name, [overrides])[0]


def compose_jobs(config_name: str, jobs: Sequence[Sequence[str]]) -> list[dict[str, Any]]:
    """:func:`compose` of every job of :func:`job_overrides`, in one Hydra context.

    A job that differs from the first only in one field's value (``key=value``, no group, no
    ``+``/``~``) is the first job's config with that value set: OmegaConf type-checks it as
    composition does, and interpolations of the field follow it. Other jobs are composed.
    """
    if not jobs:
        return []
    for job in jobs:
        check_groups(job)
    register_configs()
    GlobalHydra.instance().clear()
    parser = OverridesParser.create()
    out = []
    try:
        with initialize_config_module(CONF_MODULE, version_base=None):
            first = hydra_compose(config_name, overrides=list(jobs[0]))
            for job in jobs:
                changed = [o for o in job if o not in jobs[0]]
                key = changed[0].split("=", 1)[0] if len(changed) == 1 else ""
                if job is jobs[0]:
                    cfg = first
                elif key.replace(".", "").replace("_", "").isalnum() and key not in GROUPS:
                    cfg = first.copy()
                    OmegaConf.update(cfg, key, parser.parse_override(changed[0]).value())
                else:
                    cfg = hydra_compose(config_name, overrides=list(job))
                out.append(OmegaConf.to_container(cfg, resolve=True))
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(one_line(err)) from None
    finally:
        GlobalHydra.instance().clear()
    return out


def compose_run(overrides: Sequence[str] = ()) -> RunConfig:
    """Compose ``conf/config.yaml`` with ``overrides`` (as on the command line) and validate."""
    return build_run_config(compose("config", overrides))
