"""The scenario and algorithm registries: one entry per scenario, one per algorithm.

An entry is data (torch-free): its config schema, defaults, and the ``"module:attr"`` target of
the class that implements it, imported only when a run is built (as Hydra's ``_target_``). Every
other module asks the registry instead of switching on names. Adding a scenario: one module with
its env class (and schema), one :func:`register_scenario` call, one ``conf/scenario/<name>.yaml``
(``docs/extending.md``).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from marine_rl.config.algo import MADDPGConfig, MAPPOConfig, PIDConfig
from marine_rl.config.scenario import (
    CollisionConfig,
    MPESpeakerListenerConfig,
    NavigationConfig,
    VmasSpeakerListenerConfig,
)
from marine_rl.errors import ConfigError


def resolve_target(target: str) -> Any:
    """The object named by ``"package.module:attribute"``."""
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


# Paper Table 1 sizes, learning rates and batch sizes; updates per batch, OU scale and the logit
# penalty are ours (their measurements: docs/training.md, "MADDPG defaults").
_MADDPG_NAVIGATION = {
    "actor_hidden": [64, 64, 64],
    "critic_hidden": [64, 64],
    "lr_actor": 2e-3,
    "lr_critic": 1e-2,
    "batch_size": 1024,
    "updates_per_batch": 64,
    "ou_sigma": 0.5,
    "logit_penalty": 1e-3,
    "autocast": "none",  # 64-wide layers: bf16's casts cost more than its products save
}
_MADDPG_COLLISION = {
    "actor_hidden": [256, 256],
    "critic_hidden": [128, 128],
    "lr_actor": 5e-4,
    "lr_critic": 1e-3,
    "batch_size": 512,
    "updates_per_batch": 64,
    "ou_sigma": 0.3,
    "logit_penalty": 0.0,
    # bf16 on AMX CPUs: 1.5x float32 updates/s on 1 thread, even on 2; same 5-seed success.
    # Without AMX it is emulated, 10x slower: float32 there
    "autocast": "auto",
}


@dataclass(frozen=True)
class Scenario:
    """A scenario: schema, env, default channel, training budget and algorithm defaults.

    ``env`` names an ``EnvBase`` subclass with ``from_config(cfg, num_envs, binary_messages,
    device, dtype)`` and the metric hooks ``episode_metrics(rollout)`` / ``summarize(per_episode)``
    (:mod:`marine_rl.envs`). ``channel`` is the default channel, ``None`` for a scenario whose
    messages do not pass through one. ``algo_defaults[algo]`` fills the algorithm fields left
    ``None``.
    """

    name: str
    config: type
    env: str
    channel: str | None
    frames: int  # default training frames (env steps)
    num_envs: int  # default envs collected in parallel
    # the paper's navigation settings unless a scenario names its own
    algo_defaults: Mapping[str, Mapping[str, Any]] = field(
        default_factory=lambda: {"maddpg": _MADDPG_NAVIGATION, "iddpg": _MADDPG_NAVIGATION}
    )
    algos: tuple[str, ...] | None = None  # the algorithms it supports (None: all)

    def env_class(self) -> type:
        return resolve_target(self.env)


@dataclass(frozen=True)
class Algorithm:
    """An algorithm: schema and the class implementing :class:`marine_rl.algos.Algorithm`."""

    name: str
    config: type
    cls: str

    def algo_class(self) -> type:
        return resolve_target(self.cls)


SCENARIOS: dict[str, Scenario] = {}
ALGORITHMS: dict[str, Algorithm] = {}


def register_scenario(entry: Scenario) -> Scenario:
    """Add (or replace) a scenario entry."""
    SCENARIOS[entry.name] = entry
    return entry


def register_algorithm(entry: Algorithm) -> Algorithm:
    """Add (or replace) an algorithm entry."""
    ALGORITHMS[entry.name] = entry
    return entry


def get_scenario(name: Any) -> Scenario:
    """The entry of scenario ``name``; an unknown name lists the choices."""
    if name not in SCENARIOS:
        raise ConfigError(
            f"scenario.name={name!r} is unknown: choose one of {', '.join(sorted(SCENARIOS))}"
        )
    return SCENARIOS[name]


def get_algorithm(name: Any) -> Algorithm:
    """The entry of algorithm ``name``; an unknown name lists the choices."""
    if name not in ALGORITHMS:
        raise ConfigError(
            f"algo.name={name!r} is unknown: choose one of {', '.join(sorted(ALGORITHMS))}"
        )
    return ALGORITHMS[name]


register_algorithm(Algorithm("maddpg", MADDPGConfig, "marine_rl.algos.maddpg:MADDPG"))
register_algorithm(Algorithm("iddpg", MADDPGConfig, "marine_rl.algos.maddpg:MADDPG"))
register_algorithm(Algorithm("mappo", MAPPOConfig, "marine_rl.algos.mappo:MAPPO"))
register_algorithm(Algorithm("ippo", MAPPOConfig, "marine_rl.algos.mappo:MAPPO"))
register_algorithm(Algorithm("pid", PIDConfig, "marine_rl.algos.pid:PIDAlgorithm"))

# name, schema, env class, default channel, frames, num_envs (MADDPG defaults: navigation's)
register_scenario(
    Scenario("navigation", NavigationConfig, "marine_rl.envs.navigation:ShipNavigationEnv",
             "perfect", 400_000, 64)
)  # fmt: skip
register_scenario(
    Scenario("collision", CollisionConfig, "marine_rl.envs.collision:ShipCollisionEnv",
             "awgn", 600_000, 64,
             algo_defaults={"maddpg": _MADDPG_COLLISION, "iddpg": _MADDPG_COLLISION})
)  # fmt: skip
register_scenario(
    Scenario("mpe_speaker_listener", MPESpeakerListenerConfig,
             "marine_rl.envs.libs.mpe:MPEBatchEnv", None, 500_000, 32,
             algos=("maddpg", "iddpg", "mappo", "ippo"))
)  # fmt: skip
register_scenario(
    Scenario("vmas_speaker_listener", VmasSpeakerListenerConfig,
             "marine_rl.envs.libs.vmas:VmasSpeakerListenerEnv", None, 500_000, 64,
             algos=("maddpg", "iddpg", "mappo", "ippo"))
)  # fmt: skip
