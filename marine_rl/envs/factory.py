"""``make_env``: scenario + channel + the standard transforms, from config data (SPEC C2, E1).

Scenarios are named by ``conf/scenario/<name>.yaml`` (a ``name`` plus the fields of the
scenario's config dataclass); channels by ``conf/channel/<name>.yaml``. A scenario without a
channel gets its default one: ``perfect`` for navigation, ``awgn`` for collision (SPEC A1).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import torch
import yaml
from torchrl.envs import Compose, InitTracker, RewardSum, TransformedEnv

from marine_rl.comm.channels import ChannelConfig, make_channel
from marine_rl.envs.collision import CollisionConfig, ShipCollisionEnv
from marine_rl.envs.navigation import NavigationConfig, ShipNavigationEnv
from marine_rl.errors import ConfigError, check_fields
from marine_rl.paths import CONF_DIR

#: name -> (env class, config schema, default channel)
SCENARIOS: dict[str, tuple[type, type, str]] = {
    "navigation": (ShipNavigationEnv, NavigationConfig, "perfect"),
    "collision": (ShipCollisionEnv, CollisionConfig, "awgn"),
}


def load_conf(group: str, name: str) -> dict[str, Any]:
    """The mapping in ``conf/<group>/<name>.yaml``; unknown names list the choices."""
    path = CONF_DIR / group / f"{name}.yaml"
    if not path.is_file():
        choices = sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))
        raise ConfigError(f"{group}={name!r} is unknown: choose one of {', '.join(choices)}")
    return yaml.safe_load(path.read_text()) or {}


def scenario_config(cfg: Mapping[str, Any]) -> tuple[str, NavigationConfig | CollisionConfig]:
    """Validate a scenario mapping (``name`` + config fields) into its schema dataclass."""
    data = dict(cfg)
    name = data.pop("name", None)
    if name not in SCENARIOS:
        raise ConfigError(
            f"scenario.name={name!r} is unknown: choose one of {', '.join(SCENARIOS)}"
        )
    schema = SCENARIOS[name][1]
    check_fields(data, schema, name)
    return name, schema(**data).validate()


def make_env(
    scenario_cfg: Mapping[str, Any] | str,
    channel_cfg: Mapping[str, Any] | ChannelConfig | str | None = None,
    num_envs: int = 1,
    device: str | torch.device = "cpu",
    seed: int | None = 0,
    dtype: torch.dtype = torch.float32,
) -> TransformedEnv:
    """The scenario env with its channel, an ``InitTracker`` and per-group ``RewardSum``.

    ``scenario_cfg`` / ``channel_cfg``: a config mapping or the name of a file in ``conf/``.
    A binary channel (BSC) makes the env deliver its messages as bits.
    """
    if isinstance(scenario_cfg, str):
        scenario_cfg = load_conf("scenario", scenario_cfg)
    name, cfg = scenario_config(scenario_cfg)
    env_cls, _, default_channel = SCENARIOS[name]
    if channel_cfg is None:
        channel_cfg = default_channel
    if isinstance(channel_cfg, str):
        channel_cfg = load_conf("channel", channel_cfg)
    channel = make_channel(channel_cfg)
    kwargs = {f.name: getattr(cfg, f.name) for f in fields(cfg)}
    base = env_cls(
        num_envs=num_envs, binary_messages=channel.binary, device=device, dtype=dtype, **kwargs
    )
    reward_keys = base.reward_keys
    env = TransformedEnv(
        base,
        Compose(
            channel,
            InitTracker(),
            RewardSum(in_keys=reward_keys, reset_keys=["_reset"] * len(reward_keys)),
        ),
    )
    if seed is not None:
        env.set_seed(seed)
    return env
