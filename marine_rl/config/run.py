"""The run configuration: a composed config validated and resolved into typed parts.

``conf/config.yaml`` holds ``seed``, ``device`` and ``experiment``; the command line adds one
file from each group: ``+scenario=…``, ``+algo=…`` and optionally ``+channel=…``.
:func:`build_run_config` checks every part against its schema and resolves what the scenario
decides (its default channel, budget and algorithm defaults), so the config a run records, and
that ``--cfg job`` prints, holds the values the run uses.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from typing import Any

from marine_rl.config.channel import ChannelConfig
from marine_rl.config.registry import ALGORITHMS, SCENARIOS, get_algorithm, get_scenario
from marine_rl.config.schema import from_mapping, param, validate
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf

ROOT_FIELDS = ("seed", "device", "scenario", "algo", "channel", "experiment")
#: Fields a resumed run may change: budget, evaluation, logging.
RESUMABLE_FIELDS = (
    "frames",
    "eval_interval",
    "eval_episodes",
    "final_eval_episodes",
    "eval_seed",
    "keep_best",
    "stop_at_success",
    "checkpoint_interval",
    "threads",
    "progress",
    "output_dir",
    "loggers",
    "log_animation",
    "save_buffer",
    "keep_checkpoints",
)
#: Fields of configs saved by earlier versions (checkpoints, run dirs) that are gone: speed
#: switches that never changed results. :func:`upgrade_saved` drops them.
RETIRED_FIELDS = {"scenario": ("compile_physics",)}
#: Fields added since, per algorithm, with the value every run saved before them used (their
#: scenario default may differ now): :func:`upgrade_saved` fills them in.
ADDED_FIELDS = {"maddpg": {"autocast": "none"}, "iddpg": {"autocast": "none"}}


def default_threads(parallel_jobs: int = 1) -> int:
    """Torch threads for a run beside ``parallel_jobs - 1`` others: the usable cores shared out,
    at most 2 (beyond that these small networks gain nothing)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(2, (cores or 1) // max(1, parallel_jobs)))


def cpu_flags() -> set[str]:
    """The CPU's feature flags from ``/proc/cpuinfo`` (Linux; elsewhere none)."""
    try:
        with open("/proc/cpuinfo") as info:
            line = next((x for x in info if x.startswith("flags")), "")
    except OSError:
        return set()
    return set(line.partition(":")[2].split())


def native_bf16(device: str) -> bool:
    """Whether bfloat16 matrix products on ``device`` run in hardware: a CPU with AMX tiles
    (recent Xeons, the flag ``amx_tile``; torch's ``torch.cpu._is_amx_tile_supported``),
    where bf16 autocast made the collision update 1.5–2.2× faster. Elsewhere (AVX2 CPUs, e.g.
    an AMD EPYC without AVX512-BF16) oneDNN emulates them: a 512 × 256 by 256 × 256 product took
    49 ms in bf16 against 0.76 ms in float32. CUDA: False, bf16 was not measured there. Read
    without torch, so that ``--cfg job`` resolves ``algo.autocast: auto`` before torch loads."""
    return device.startswith("cpu") and "amx_tile" in cpu_flags()


def upgrade_saved(raw: Mapping[str, Any]) -> dict[str, Any]:
    """A saved config (a plain dict) without the :data:`RETIRED_FIELDS` of earlier versions and
    with their values of the :data:`ADDED_FIELDS`."""
    out = dict(raw)
    for group, names in RETIRED_FIELDS.items():
        if isinstance(out.get(group), Mapping):
            out[group] = {k: v for k, v in out[group].items() if k not in names}
    algo = out.get("algo")
    if isinstance(algo, Mapping):
        out["algo"] = {**ADDED_FIELDS.get(algo.get("name"), {}), **algo}
    return out


@dataclass
class ExperimentConfig:
    """Budget, evaluation, checkpointing and logging of one run (``experiment.*``)."""

    frames: int | None = param(None, 1)  # total env steps; None: the scenario's default
    num_envs: int | None = param(None, 1)  # envs stepped in parallel; None: scenario default
    eval_interval: int = param(50_000, 1)  # frames between evaluations
    eval_episodes: int = param(200, 1)  # episodes per training-time evaluation
    final_eval_episodes: int = param(1000, 0)  # episodes of the final evaluation (eval.json)
    eval_seed: int = param(10_000, 0)  # held-out seeds: eval_seed + seed
    checkpoint_interval: int = param(50_000, 1)  # frames between checkpoints
    # torch CPU threads; None: the cores this process may use, at most 2 (a sweep's parallel
    # jobs share them); measurements: docs/training.md, "Update speed"
    threads: int | None = param(None, 1)
    progress: bool = True  # progress bar on the terminal
    # also keep the policy of the best training-time evaluation (best.pt) and score it on the
    # final evaluation's episodes (eval_best.json)
    keep_best: bool = False
    # stop training once a training-time evaluation reaches this success rate (frames-to-
    # threshold studies); the final evaluation still runs, eval.json records the frames
    stop_at_success: float | None = param(None, 0, 1)
    output_dir: str | None = None  # None: Hydra's run dir
    loggers: list[str] = param(["tensorboard"], choices=("tensorboard", "csv"))
    log_animation: bool = False  # log an animation of one final-evaluation episode
    save_buffer: bool = True  # checkpoints keep the replay buffer (else resume starts it empty)
    keep_checkpoints: int = param(1, 1)  # checkpoints kept: the last one, and K - 1 before it
    # start the networks (and their targets) from another run's policy, a run dir, model or
    # checkpoint with the same networks (maddpg/iddpg; optimisers, noise and buffer start
    # fresh): a curriculum, e.g. fleet sizes with algo.fleet=true
    init_from: str | None = None


@dataclass
class RunConfig:
    """A validated, resolved run: what training builds from and what a checkpoint records."""

    seed: int
    device: str
    scenario: Any  # the scenario's schema instance
    algo: Any  # the algorithm's schema instance
    channel: ChannelConfig | None  # None: the scenario has no channel
    experiment: ExperimentConfig

    @property
    def scenario_name(self) -> str:
        return self.scenario.name

    def to_dict(self) -> dict[str, Any]:
        """Plain containers (YAML / checkpoint)."""
        return {
            "seed": self.seed,
            "device": self.device,
            "scenario": asdict(self.scenario),
            "algo": asdict(self.algo),
            "channel": asdict(self.channel) if self.channel is not None else None,
            "experiment": asdict(self.experiment),
        }


def _group(raw: Mapping[str, Any], part: str, choices: str) -> dict[str, Any]:
    value = raw.get(part)
    if value is None:
        raise ConfigError(f"no {part}: add +{part}=<name> with one of {choices}")
    if not isinstance(value, Mapping):
        raise ConfigError(f"{part}={value!r} must be a config group: add +{part}=<name>")
    return dict(value)


def _channel(raw: Any, scenario) -> ChannelConfig | None:
    if scenario.channel is None:
        if raw is not None:
            raise ConfigError(
                f"channel: scenario '{scenario.name}' has no channel (its messages are part of "
                "its observations): drop +channel"
            )
        return None
    data = dict(raw) if raw is not None else load_conf("channel", scenario.channel)
    return from_mapping(ChannelConfig, data, "channel.")


def build_run_config(raw: Mapping[str, Any]) -> RunConfig:
    """Validate a composed config (a plain dict) into a resolved :class:`RunConfig`."""
    unknown = sorted(set(raw) - set(ROOT_FIELDS))
    if unknown:
        raise ConfigError(f"{unknown[0]} is not a config field: allowed {', '.join(ROOT_FIELDS)}")
    scenario_raw = _group(raw, "scenario", ", ".join(sorted(SCENARIOS)))
    algo_raw = _group(raw, "algo", ", ".join(sorted(ALGORITHMS)))
    entry = get_scenario(scenario_raw.get("name"))
    scenario = from_mapping(entry.config, scenario_raw, "scenario.")
    algo_entry = get_algorithm(algo_raw.get("name"))
    if entry.algos is not None and algo_entry.name not in entry.algos:
        raise ConfigError(
            f"algo.name={algo_entry.name!r} is not available for scenario '{entry.name}': "
            f"choose one of {', '.join(entry.algos)}"
        )
    defaults = entry.algo_defaults.get(algo_entry.name, {})
    merged = {**algo_raw, **{k: v for k, v in defaults.items() if algo_raw.get(k) is None}}
    algo = from_mapping(algo_entry.config, merged, "algo.")
    if hasattr(algo, "check_resolved"):
        algo.check_resolved("algo.")
    channel = _channel(raw.get("channel"), entry)
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed={seed!r} must be an integer >= 0")
    device = raw.get("device", "cpu")
    if not isinstance(device, str) or not (device == "cpu" or device.startswith("cuda")):
        raise ConfigError(f"device={device!r}: choose cpu or cuda[:index]")
    if getattr(algo, "autocast", None) == "auto":
        algo = replace(algo, autocast="bf16" if native_bf16(device) else "none")
    experiment = from_mapping(ExperimentConfig, dict(raw.get("experiment") or {}), "experiment.")
    experiment = replace(
        experiment,
        frames=experiment.frames or entry.frames,
        num_envs=experiment.num_envs or entry.num_envs,
    )
    return RunConfig(seed, device, scenario, algo, channel, validate(experiment, "experiment."))


@dataclass
class EvaluateConfig:
    """``python -m marine_rl.evaluate <target> …`` (``conf/evaluate.yaml``)."""

    target: str = ""  # run dir, model directory or name, or checkpoint file
    episodes: int = param(1000, 1)
    seed: int | None = param(
        None, 0
    )  # None: the run's final-evaluation seed (eval_seed + seed + 1)
    tag: str | None = None  # file names: eval_<tag>.json; None: the channel's name
    output_dir: str | None = None  # None: Hydra's run dir (outputs/evaluate/…)
    save_trajectories: bool = False  # the rollout as trajectories_<tag>.pt
    render: bool = False  # a top view of the first episode as episode_<tag>.png
    channel: Any = None  # another channel than the one trained with (+channel=…)
    scenario: Any = None  # changes to the trained scenario's fields (scenario.<field>=…)
    episodes_per_case: int = param(1, 1)  # with scenario.file: episodes of each case
    # a runtime safety layer between policy and env (collision; marine_rl.maritime.safety),
    # reported apart from the policy: "rudder" changes a ship's rudder command, as little as
    # it can, when its prediction over safety_horizon [s] brings a ship it gives way to closer
    # than safety_distance [L] (None: the scenario's safe_distance)
    safety: str = param("none", choices=("none", "rudder"))
    safety_horizon: float = param(40.0, 0.0, low_open=True)
    safety_distance: float | None = param(None, 0.0, low_open=True)
