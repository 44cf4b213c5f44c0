"""Train: ``python -m marine_rl.train +scenario=collision +algo=maddpg [+channel=…] [key=value …]``
(also ``marine-rl-train``).

Hydra composes ``conf/config.yaml`` with one file from each group. Before torch loads, every
job's config is composed and validated (:mod:`marine_rl.config.store`): a bad value answers in
one line on stderr with exit status 2 and nothing on disk. ``--cfg job`` prints the values the
run will use. The task builds an :class:`~marine_rl.experiment.Experiment` in the Hydra run dir
(``experiment.output_dir`` overrides it), runs it, prints the final evaluation as JSON and
returns its success rate, so Hydra's sweepers (Optuna, Nevergrad) can optimise it.
"""

from __future__ import annotations

import json
import os
import shlex
import sys
from pathlib import Path

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from marine_rl.config.run import build_run_config, default_threads
from marine_rl.config.store import (
    check_writable_target,
    compose_jobs,
    job_overrides,
    normalize_overrides,
    register_configs,
)
from marine_rl.errors import ConfigError
from marine_rl.resources import CONF_PACKAGE, discard_if_empty

_HYDRA_FLAGS_WITH_VALUE = (
    "--cfg",
    "-c",
    "--package",
    "-p",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--info",
    "-i",
)


def overrides_of(argv: list[str]) -> list[str]:
    """The ``key=value`` overrides of a Hydra command line (flags and their values dropped)."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg in _HYDRA_FLAGS_WITH_VALUE:
            skip = True
        elif not arg.startswith("-"):
            out.append(arg)
    return out


def preflight(argv: list[str]) -> None:
    """Compose and validate every job of the command line (torch-free); ``--cfg job`` prints
    the resolved config of the first job and exits.

    Any error refuses a single run. A sweep is refused when Hydra could not compose one of its
    jobs (an unknown key, a wrong type) or when every job is invalid; otherwise its invalid jobs
    report their error when Hydra reaches them and the others run.
    """
    if any(a in argv for a in ("--help", "-h", "--hydra-help", "--shell-completion", "-sc")):
        return
    runs, errors = [], []
    for raw in compose_jobs("config", job_overrides(overrides_of(argv))):  # else refused
        try:
            runs.append(build_run_config(raw))
        except ConfigError as err:
            errors.append(err)
    multirun = any(a in ("-m", "--multirun") for a in argv)
    if errors and (not multirun or not runs):
        raise errors[0]
    if "--cfg" in argv or "-c" in argv:
        flag = "--cfg" if "--cfg" in argv else "-c"
        if argv[argv.index(flag) + 1 :][:1] == ["job"]:
            print(yaml.safe_dump(runs[0].to_dict(), sort_keys=False), end="")
            sys.exit(0)


def _task(cfg: DictConfig) -> float | None:
    from marine_rl.experiment import Experiment, RunInterrupted  # torch: once the config is good

    raw = OmegaConf.to_container(cfg, resolve=True)
    hydra = HydraConfig.get()
    experiment = raw.get("experiment") or {}
    if hydra.mode.name == "MULTIRUN" and experiment.get("threads") is None:
        jobs = OmegaConf.select(hydra, "launcher.n_jobs", default=1) or 1  # joblib: parallel jobs
        raw["experiment"] = {**experiment, "threads": default_threads(jobs if jobs > 0 else 64)}
    try:
        run = build_run_config(raw)
        out = run.experiment.output_dir or HydraConfig.get().runtime.output_dir
        summary = Experiment(run, Path(out)).run()
    except RunInterrupted as stop:
        overrides = [o for o in HydraConfig.get().overrides.task if "output_dir=" not in o]
        resume = shlex.join(["python", "-m", "marine_rl.train", *overrides])
        print(
            f"{stop}; resume with: {resume} experiment.output_dir={shlex.quote(str(out))}",
            file=sys.stderr,
        )
        sys.exit(128 + stop.signal)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        discard_if_empty(Path(HydraConfig.get().runtime.output_dir))
        if HydraConfig.get().mode.name == "MULTIRUN":
            return None  # a bad job of a sweep reports and the others run
        sys.exit(2)
    if summary:
        print(json.dumps(summary))
        return summary["success_rate"]
    return None


def main() -> None:
    """Entry point of ``python -m marine_rl.train`` and ``marine-rl-train``."""
    try:
        sys.argv = [sys.argv[0], *normalize_overrides(sys.argv[1:], "experiment.output_dir")]
        check_writable_target(sys.argv[1:], "experiment.output_dir")
        preflight(sys.argv[1:])
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    os.environ.setdefault("HYDRA_FULL_ERROR", "0")
    register_configs()
    hydra.main(version_base=None, config_path=CONF_PACKAGE, config_name="config")(_task)()


if __name__ == "__main__":
    main()
