"""Trained policies from run directories, checkpoints and the shipped ``models/``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import TransformedEnv

from marine_rl.algos import make_algo
from marine_rl.config.run import RunConfig, build_run_config, upgrade_saved
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.experiment.evaluation import evaluate_policy
from marine_rl.experiment.resources import check_resources
from marine_rl.resources import find_model


def policy_from_checkpoint(
    ckpt: dict[str, Any],
    num_envs: int = 1,
    seed: int = 0,
    config: dict[str, Any] | None = None,
) -> tuple[TensorDictModuleBase, TransformedEnv, RunConfig]:
    """(deterministic policy, env with ``num_envs`` envs seeded ``seed``, run config) of a loaded
    checkpoint; ``config`` replaces its config (e.g. another channel)."""
    saved = upgrade_saved(ckpt["config"])
    run = build_run_config(upgrade_saved(config) if config else saved)
    trained = build_run_config(saved).channel
    if trained is not None and run.channel is not None and trained.binary != run.channel.binary:
        kind = "bits" if trained.binary else "real-valued messages"
        raise ConfigError(
            f"channel.name={run.channel.name!r} does not fit the policy: it was trained to send "
            f"{kind} over '{trained.name}'; evaluate it under "
            + ("bsc" if trained.binary else "perfect, blocked or awgn")
        )
    check_resources(run, num_envs)
    env = make_env(
        run.scenario,
        run.channel,
        num_envs=num_envs,
        device=run.device,
        seed=seed,
        compile_kernels=False,
    )
    algo = make_algo(run.algo, env, run.experiment.frames, run.device)
    algo.load_state_dict(ckpt["algo"])
    return algo.policy, env, run


def load_policy(
    name_or_path: str | Path, num_envs: int = 1, seed: int = 0
) -> tuple[TensorDictModuleBase, TransformedEnv]:
    """A trained policy (TorchRL module, deterministic under ``ExplorationType.DETERMINISTIC``)
    and a matching env of ``num_envs`` envs.

    ``name_or_path``: a shipped model's name (``"collision_maddpg"``), a run or model directory,
    or a checkpoint file.

        policy, env = load_policy("collision_maddpg", num_envs=16)
        rollout = env.rollout(env.base_env.max_steps, policy)
    """
    policy, env, _ = policy_from_checkpoint(
        load_checkpoint(find_model(name_or_path)), num_envs, seed
    )
    return policy, env


def evaluate_checkpoint(
    path: str | Path, episodes: int, seed: int, config: dict[str, Any] | None = None
) -> tuple[RunConfig, dict[str, Any], dict[str, torch.Tensor], TensorDictBase]:
    """Load a run directory, model or checkpoint and run its deterministic policy on
    ``episodes`` episodes seeded ``seed``; ``config`` replaces the checkpoint's.

    Returns (run config, summary, per-episode tensors, the rollout).
    """
    policy, env, run = policy_from_checkpoint(
        load_checkpoint(find_model(path)), episodes, seed, config
    )
    summary, per_episode, rollout = evaluate_policy(env, policy, seed)
    return run, summary, per_episode, rollout
