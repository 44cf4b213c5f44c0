"""Reading episodes out of rollouts: the pieces every scenario's metrics share.

A rollout here is ``env.rollout(...)`` over ``E`` envs with ``break_when_any_done=False``: a
TensorDict ``[E, T]``. Each env contributes its **first** episode (up to its first ``done``), so
``E`` envs give ``E`` independent episodes.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from marine_rl.analysis.stats import wilson_interval


def first_episode_end(rollout: TensorDictBase) -> torch.Tensor:
    """Index [E] of each env's first ``done`` step (the last step if it never ended)."""
    done = rollout.get(("next", "done"))[..., 0]
    T = done.shape[-1]
    return torch.where(done.any(-1), done.float().argmax(-1), T - 1)


def at_end(x: torch.Tensor, end: torch.Tensor) -> torch.Tensor:
    """``x [E, T, ...]`` at each env's step ``end [E]``: ``[E, ...]``."""
    return x[torch.arange(x.shape[0], device=x.device), end]


def path_length(rollout: TensorDictBase, end: torch.Tensor) -> torch.Tensor:
    """Distance sailed [m] per env and ship up to the end of the first episode: [E, n]."""
    start = rollout.get(("ships", "info", "position"))[:, :1]
    pos = torch.cat((start, rollout.get(("next", "ships", "info", "position"))), dim=1)
    seg = torch.linalg.vector_norm(pos[:, 1:] - pos[:, :-1], dim=-1)  # [E, T, n]
    valid = torch.arange(seg.shape[1], device=seg.device) <= end.unsqueeze(-1)
    return (seg * valid.unsqueeze(-1)).sum(1)


def rate(flags: torch.Tensor) -> dict[str, float | list[float] | int]:
    """Rate of a boolean tensor with its 95% Wilson interval and count."""
    k, n = int(flags.sum()), int(flags.numel())
    low, high = wilson_interval(k, n)
    return {"rate": k / n if n else float("nan"), "ci95": [low, high], "n": n}


def rate_summary(per_episode: dict[str, torch.Tensor]) -> dict:
    """Success with its interval, steps to goal (successful episodes), final distance and path."""
    success = per_episode["success"]
    ok_steps = per_episode["steps"][success]
    success_rate = rate(success)
    return {
        "episodes": int(success.numel()),
        "success_rate": success_rate["rate"],
        "success_ci95": success_rate["ci95"],
        "steps_to_goal_mean": float(ok_steps.mean()) if ok_steps.numel() else None,
        "final_distance_mean": float(per_episode["final_distance"].mean()),
        "path_length_mean": float(per_episode["path_length"].mean()),
    }


def team_reward_group(td: TensorDictBase) -> str:
    """The group whose reward is the team's: ``ships`` where it exists, else the first group."""
    groups = [
        k[0]
        for k in td.get("next").keys(True, True)
        if isinstance(k, tuple) and k[1:] == ("reward",)
    ]
    if not groups:
        raise KeyError("no (group, 'reward') entry under 'next'")
    return "ships" if "ships" in groups else groups[0]


def episode_reward_key(td: TensorDictBase) -> tuple[str, str, str]:
    """``("next", group, "episode_reward")`` of :func:`team_reward_group` (``RewardSum``'s sum)."""
    return ("next", team_reward_group(td), "episode_reward")
