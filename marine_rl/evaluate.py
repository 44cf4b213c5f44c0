"""Evaluate a trained policy on held-out seeds (also ``marine-rl-evaluate``).

    python -m marine_rl.evaluate <run dir | model | checkpoint> [episodes=N] [seed=S]
                                 [+channel=<name>] [channel.<field>=<value>] [tag=T]
                                 [scenario.<field>=<value>] [save_trajectories=true]
                                 [render=true] [output_dir=DIR]

A Hydra app (``conf/evaluate.yaml``; ``--help``, ``-m`` sweeps such as
``-m +channel=bsc channel.p_e=0,0.1,0.2``). It runs the deterministic policy for N episodes (one
per env, each env's first episode) and prints one JSON object on its last line: success rate
with its 95% Wilson interval, steps to goal, and for collision the collision rate, COLREGs
compliance and per-encounter success. ``+channel=…`` evaluates under another channel than the
one trained with; ``channel.<field>=…`` alone changes a field of the trained one;
``scenario.<field>=…`` changes a field of the trained scenario (``scenario.n_ships=N``: exactly
N ships, also for a policy trained on a mix of fleet sizes).
With ``scenario.file=<name|yaml>`` (collision) it scores the file's cases instead
(:mod:`marine_rl.experiment.cases`; ``episodes_per_case=K``): the per-case table on stdout, then
the JSON with ``cases`` and ``cases_passed``; ``render=true`` draws every case in one figure.
The JSON is written to ``<output_dir>/eval_<tag>.json`` and, in marl-eval's format,
``eval_<tag>_marl_eval.json`` (not for a scenario file).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from marine_rl.config.run import EvaluateConfig
from marine_rl.config.schema import from_mapping
from marine_rl.config.store import (
    check_writable_target,
    compose_jobs,
    job_overrides,
    normalize_overrides,
    register_configs,
)
from marine_rl.errors import ConfigError, check_output_dir
from marine_rl.resources import CONF_PACKAGE, discard_if_empty, find_model
from marine_rl.train import overrides_of

USAGE = "usage: python -m marine_rl.evaluate <run dir|model|checkpoint> [key=value ...]"


def command_line(argv: list[str]) -> list[str]:
    """Hydra arguments of an evaluate command line: the target becomes ``target=…``, a
    ``channel.<field>=…`` without ``+channel`` becomes ``+channel.<field>=…`` (a change to the
    trained channel)."""
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-m", "--multirun")):
        if any(a in argv for a in ("--help", "-h", "--hydra-help")):
            return argv
        raise ConfigError(USAGE)
    flags = [a for a in argv if a in ("-m", "--multirun")]
    rest = [a for a in argv if a not in flags]
    if not rest or "=" in rest[0]:
        raise ConfigError(USAGE)
    target, options = rest[0], rest[1:]
    new_channel = any(a.startswith("+channel=") for a in options)
    options = ["+" + a if a.startswith("channel.") and not new_channel else a for a in options]
    options = ["+" + a if a.startswith("scenario.") else a for a in options]
    return normalize_overrides([*flags, f"target={target}", *options], "output_dir", EvaluateConfig)


def resolve(raw: dict[str, Any]) -> tuple[EvaluateConfig, dict[str, Any] | None, dict[str, Any]]:
    """The validated options, the channel override to apply (None: the trained channel) and
    the changes to the trained scenario's fields."""
    channel = raw.pop("channel", None)
    scenario = raw.pop("scenario", None) or {}
    options = from_mapping(EvaluateConfig, raw, "")
    find_model(options.target)
    return options, channel, dict(scenario)


def _task(cfg: DictConfig) -> float | None:
    from marine_rl.experiment.evaluate_run import evaluate_run  # torch: once the options are good

    options, channel, scenario = resolve(OmegaConf.to_container(cfg, resolve=True))
    out = Path(options.output_dir or HydraConfig.get().runtime.output_dir)
    try:
        check_output_dir("output_dir", out)
        summary = evaluate_run(options, channel, out, scenario)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        discard_if_empty(out)
        if HydraConfig.get().mode.name == "MULTIRUN":
            return None
        sys.exit(2)
    print(json.dumps(summary))
    return summary["success_rate"]


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = command_line(argv)
        check_writable_target(args, "output_dir")
        if not any(a in args for a in ("--help", "-h", "--hydra-help")):
            for raw in compose_jobs("evaluate", job_overrides(overrides_of(args))):
                resolve(raw)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    os.environ.setdefault("HYDRA_FULL_ERROR", "0")
    register_configs()
    saved = sys.argv
    sys.argv = [saved[0], *args]
    try:
        hydra.main(version_base=None, config_path=CONF_PACKAGE, config_name="evaluate")(_task)()
    except SystemExit as stop:
        return int(stop.code or 0)
    finally:
        sys.argv = saved
    return 0


if __name__ == "__main__":
    sys.exit(main())
