"""``make_env``: a registered scenario with its channel and the standard transforms.

The scenario and the channel come as config mappings, schema instances or names of files in
``conf/``; the registry (:mod:`marine_rl.config.registry`) says which env class builds the
scenario and which channel it gets by default.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import torch
from torchrl.envs import Compose, InitTracker, RewardSum, TransformedEnv

from marine_rl.comm.channels import CHANNELS, make_channel
from marine_rl.config.channel import ChannelConfig
from marine_rl.config.registry import get_scenario
from marine_rl.config.scenario import ScenarioConfig
from marine_rl.config.schema import from_mapping
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf


def scenario_config(cfg: Mapping[str, Any] | ScenarioConfig | str) -> ScenarioConfig:
    """A validated scenario schema instance from a mapping (with ``name``), instance or name."""
    if isinstance(cfg, str):
        cfg = {"name": cfg, **load_conf("scenario", cfg)}  # the thin YAML may omit its name
    if isinstance(cfg, ScenarioConfig):
        return from_mapping(type(cfg), vars(cfg), "scenario.")
    entry = get_scenario(dict(cfg).get("name"))
    return from_mapping(entry.config, dict(cfg), "scenario.")


def channel_config(cfg: Mapping[str, Any] | ChannelConfig | str) -> ChannelConfig:
    """A validated channel config from a mapping, an instance or a name."""
    if isinstance(cfg, str):
        cfg = load_conf("channel", cfg)
    data = vars(cfg) if isinstance(cfg, ChannelConfig) else dict(cfg)
    return from_mapping(ChannelConfig, data, "channel.")


def make_env(
    scenario_cfg: Mapping[str, Any] | ScenarioConfig | str,
    channel_cfg: Mapping[str, Any] | ChannelConfig | str | None = None,
    num_envs: int = 1,
    device: str | torch.device = "cpu",
    seed: int | None = 0,
    dtype: torch.dtype = torch.float32,
    compile_kernels: bool | None = None,
) -> TransformedEnv:
    """The scenario's env with its channel, an ``InitTracker`` and per-group ``RewardSum``.

    ``channel_cfg=None`` gives the scenario's default channel. A binary channel (BSC) makes the
    env deliver its messages as bits. ``compile_kernels`` overrides the ship scenarios' field of
    that name (evaluation envs step a few times: ``False`` spares them the compile).
    """
    cfg = scenario_config(scenario_cfg)
    if compile_kernels is not None and hasattr(cfg, "compile_kernels"):
        cfg = replace(cfg, compile_kernels=compile_kernels)
    entry = get_scenario(cfg.name)
    if entry.channel is None and channel_cfg is not None:
        raise ConfigError(f"channel: scenario '{cfg.name}' has no channel")
    channel_cfg = None if entry.channel is None else channel_config(channel_cfg or entry.channel)
    binary = channel_cfg is not None and CHANNELS[channel_cfg.name].binary
    base = entry.env_class().from_config(
        cfg, num_envs=num_envs, binary_messages=binary, device=device, dtype=dtype
    )
    transforms = []
    if channel_cfg is not None:  # each received message normalised alone (AWGN)
        transforms.append(make_channel(channel_cfg, message_dim=base.message_dim))
    reward_keys = base.reward_keys
    env = TransformedEnv(
        base,
        Compose(
            *transforms,
            *base.extra_transforms(),
            InitTracker(),
            RewardSum(in_keys=reward_keys, reset_keys=["_reset"] * len(reward_keys)),
        ),
    )
    if seed is not None:
        env.set_seed(seed)
    return env
