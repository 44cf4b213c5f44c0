"""Evaluation on held-out seeds: the deterministic policy, one episode per env, the metrics JSON.

The scenario's env computes its own per-episode metrics and their summary (the
``episode_metrics`` / ``summarize`` hooks of the registered env class); this module runs the
rollout and adds what every scenario shares (the mean team return).
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marine_rl.envs.episodes import episode_reward_key, first_episode_end


@torch.no_grad()
def evaluate_policy(
    env, policy, seed: int
) -> tuple[dict[str, Any], dict[str, torch.Tensor], TensorDictBase]:
    """Run ``policy`` deterministically for one episode per env of ``env`` (seeded ``seed``,
    the env and torch's generator for a policy that samples).

    Returns (summary JSON dict, per-episode tensors, the rollout ``[E, T]``).
    """
    env.set_seed(seed)
    base = env.base_env
    # a policy that samples as it evaluates (a Gumbel head with gumbel_eval=sample) draws from
    # torch's global generator: seeded here, in a fork that leaves the caller's stream as it was
    devices = [torch.cuda.current_device()] if torch.cuda.is_available() else []
    with (
        torch.random.fork_rng(devices=devices),
        set_exploration_type(ExplorationType.DETERMINISTIC),
    ):
        torch.manual_seed(seed)
        rollout = env.rollout(
            base.max_steps, policy, break_when_any_done=False, break_when_all_done=True
        )
    per_episode = base.episode_metrics(rollout)
    summary = base.summarize(per_episode)
    returns = rollout.get(episode_reward_key(rollout))[..., 0, 0]  # [E, T]
    first = rollout.get(("next", "done"))[..., 0].float().argmax(-1)  # each env's first done
    summary["return_mean"] = float(returns[torch.arange(returns.shape[0]), first].mean())
    return summary, per_episode, rollout


def group_returns(batch: TensorDictBase) -> dict[str, float]:
    """Mean episode return per agent group over the episodes that ended in ``batch``."""
    done = batch.get(("next", "done"))[..., 0]
    if not bool(done.any()):
        return {}
    out = {}
    for key in batch.get("next").keys(True, True):
        if isinstance(key, tuple) and key[-1] == "episode_reward":
            out[key[0]] = float(batch.get(("next", *key))[..., 0, 0][done].mean())
    return out


def marl_eval_json(
    summary: dict[str, Any], per_episode: dict[str, torch.Tensor], rollout: TensorDictBase, meta
) -> dict[str, Any]:
    """The evaluation in marl-eval's raw format: ``{env: {task: {algo: {seed: {...}}}}}`` with
    per-episode returns and success under ``absolute_metrics`` (marl-eval's convention)."""
    returns = rollout.get(episode_reward_key(rollout))[..., 0, 0]
    end = first_episode_end(rollout)
    per_return = returns[torch.arange(len(end)), end].tolist()
    metrics = {
        "return": per_return,
        "success": per_episode["success"].float().tolist(),
        "steps": per_episode["steps"].tolist(),
    }
    step = {"step_count": int(meta["frames"]), **metrics}
    run = {
        "step_0": step,
        "absolute_metrics": {**metrics, "success_rate": [summary["success_rate"]]},
    }
    return {"marine_rl": {meta["scenario"]: {meta["algo"]: {f"seed_{meta['seed']}": run}}}}
