"""The run configuration: Hydra's composed dict validated into typed parts (SPEC L4–L6, Q1).

``conf/config.yaml`` holds ``seed``, ``device`` and ``experiment``; the command line adds one
file from each group: ``+scenario=…``, ``+algo=…`` and optionally ``+channel=…`` (the scenario's
default channel otherwise). :func:`build_run_config` checks every part against its schema and
raises :class:`~marine_rl.errors.ConfigError` with a one-line message naming the field.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from marine_rl.comm.channels import ChannelConfig
from marine_rl.envs.factory import SCENARIOS, scenario_config
from marine_rl.errors import ConfigError, check_bools, check_range
from marine_rl.paths import CONF_DIR

#: Per scenario: training frames (env steps) and parallel envs that finish on a 2-core CPU within
#: the budget stated in docs/training.md.
EXPERIMENT_DEFAULTS: dict[str, dict[str, int]] = {
    "navigation": {"frames": 400_000, "num_envs": 64},
    "collision": {"frames": 600_000, "num_envs": 64},
    "mpe_speaker_listener": {"frames": 500_000, "num_envs": 32},
}


@dataclass
class ExperimentConfig:
    """Budget, evaluation, checkpointing and logging of one run (``experiment.*``)."""

    frames: int | None = None  # total env steps; None: the scenario's default
    num_envs: int | None = None  # envs stepped in parallel for collection
    eval_interval: int = 50_000  # frames between evaluations
    eval_episodes: int = 200  # episodes per training-time evaluation
    final_eval_episodes: int = 1000  # episodes of the final evaluation (eval.json)
    eval_seed: int = 10_000  # held-out seeds: eval_seed + seed
    checkpoint_interval: int = 50_000  # frames between checkpoints
    threads: int = 1  # torch CPU threads (1 is fastest for these small networks)
    progress: bool = True  # progress bar on the terminal
    # also keep the policy of the best training-time evaluation (best.pt) and score it on the
    # final evaluation's episodes (eval_best.json): the final policy of an oscillating run
    # need not be its best, and the selection episodes are not the scoring ones
    keep_best: bool = False
    output_dir: str | None = None  # None: Hydra's run dir

    def validate(self) -> ExperimentConfig:
        check_bools("experiment.", self)
        if self.frames is not None:
            check_range("experiment.frames", self.frames, 1, None)
        if self.num_envs is not None:
            check_range("experiment.num_envs", self.num_envs, 1, None)
        check_range("experiment.eval_interval", self.eval_interval, 1, None)
        check_range("experiment.eval_episodes", self.eval_episodes, 1, None)
        check_range("experiment.final_eval_episodes", self.final_eval_episodes, 0, None)
        check_range("experiment.checkpoint_interval", self.checkpoint_interval, 1, None)
        check_range("experiment.threads", self.threads, 1, None)
        return self

    def resolved(self, scenario: str) -> ExperimentConfig:
        defaults = EXPERIMENT_DEFAULTS[scenario]
        out = ExperimentConfig(**asdict(self))
        out.frames = self.frames or defaults["frames"]
        out.num_envs = self.num_envs or defaults["num_envs"]
        return out


@dataclass
class RunConfig:
    """A validated run: what ``train`` needs, and what a checkpoint records."""

    seed: int
    device: str
    scenario: dict[str, Any]
    algo: dict[str, Any]
    channel: dict[str, Any] | None
    experiment: ExperimentConfig

    @property
    def scenario_name(self) -> str:
        return self.scenario["name"]

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["experiment"] = asdict(self.experiment)
        return out


def _dataclass_from(schema: type, data: Mapping[str, Any], prefix: str):
    allowed = [f.name for f in fields(schema)]
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{prefix}.{unknown[0]} is not a field of {prefix}: allowed {', '.join(allowed)}"
        )
    return schema(**data)


def build_run_config(raw: Mapping[str, Any]) -> RunConfig:
    """Validate a composed config (a plain dict) into a :class:`RunConfig`."""
    from marine_rl.algos import ALGOS  # the algorithms import the envs; keep this module light

    if raw.get("scenario") is None:
        raise ConfigError(
            f"no scenario: add +scenario=<name> with one of {', '.join(scenario_choices())}"
        )
    if raw.get("algo") is None:
        raise ConfigError(f"no algorithm: add +algo=<name> with one of {', '.join(ALGOS)}")
    unknown = sorted(set(raw) - {"seed", "device", "scenario", "algo", "channel", "experiment"})
    if unknown:
        raise ConfigError(
            f"{unknown[0]} is not a config field: allowed seed, device, scenario, "
            "algo, channel, experiment"
        )
    scenario = dict(raw["scenario"])
    if scenario.get("name") in SCENARIOS:
        scenario_config(scenario)
    elif scenario.get("name") == "mpe_speaker_listener":
        from marine_rl.envs.mpe import mpe_config

        mpe_config(scenario)
    else:
        raise ConfigError(
            f"scenario.name={scenario.get('name')!r} is unknown: "
            f"choose one of {', '.join(scenario_choices())}"
        )
    algo = dict(raw["algo"])
    if algo.get("name") not in ALGOS:
        raise ConfigError(
            f"algo.name={algo.get('name')!r} is unknown: choose one of {', '.join(ALGOS)}"
        )
    _dataclass_from(ALGOS[algo["name"]][0], algo, "algo").validate()
    if algo["name"] == "pid" and scenario["name"] == "mpe_speaker_listener":
        raise ConfigError(
            "algo.name=pid steers ships: not available for scenario 'mpe_speaker_listener'"
        )
    channel = raw.get("channel")
    if channel is not None:
        channel = dict(channel)
        ChannelConfig.from_mapping(channel).validate()
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed={seed!r} must be an integer >= 0")
    device = str(raw.get("device", "cpu"))
    if not (device == "cpu" or device.startswith("cuda")):
        raise ConfigError(f"device={device!r}: choose cpu or cuda[:index]")
    experiment = _dataclass_from(ExperimentConfig, raw.get("experiment") or {}, "experiment")
    experiment = experiment.validate().resolved(scenario["name"])
    return RunConfig(seed, device, scenario, algo, channel, experiment)


def scenario_choices() -> list[str]:
    """Scenario names available as ``+scenario=<name>``."""
    return sorted(p.stem for p in (CONF_DIR / "scenario").glob("*.yaml"))
