"""Evaluate a trained policy on held-out seeds (SPEC L8).

    python -m marine_rl.evaluate <run dir | checkpoint> [episodes=N] [seed=S]
                                 [+channel=<name>] [channel.<field>=<value>]
                                 [save_trajectories=true] [render=true]

Runs the deterministic policy for N episodes (one per env of a batch, each env's first
episode) and prints one JSON object on its last line: success rate with its 95% Wilson interval,
steps to goal, and for collision the collision rate, COLREGs compliance and per-encounter
success. ``+channel=…`` evaluates under another channel than the one trained with.
The JSON is also written to ``<run dir>/eval_<tag>.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marine_rl.checkpoint import load_checkpoint
from marine_rl.envs.factory import load_conf
from marine_rl.errors import ConfigError
from marine_rl.metrics import episode_metrics, episode_reward_key, summarize


@torch.no_grad()
def evaluate_policy(
    env, policy, scenario: str, seed: int
) -> tuple[dict[str, Any], dict[str, torch.Tensor], TensorDictBase]:
    """Run ``policy`` deterministically for one episode per env of ``env`` (seeded with ``seed``).

    Returns (summary JSON dict, per-episode tensors, the rollout).
    """
    env.set_seed(seed)
    max_steps = env.base_env.max_steps
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(
            max_steps, policy, break_when_any_done=False, break_when_all_done=True
        )
    reach_distance = getattr(env.base_env, "reach_distance", None)  # mpe_speaker_listener
    per_episode = episode_metrics(rollout, scenario, reach_distance=reach_distance)
    summary = summarize(per_episode, scenario)
    if reach_distance is not None:
        summary["reach_distance"] = float(reach_distance)
    done = rollout.get(("next", "done"))[..., 0]
    returns = rollout.get(episode_reward_key(rollout))[..., 0, 0]
    first = done.float().argmax(-1)
    summary["return_mean"] = float(returns[torch.arange(len(first)), first].mean())
    return summary, per_episode, rollout


def evaluate_checkpoint(
    path: Path, episodes: int, seed: int, config: dict[str, Any] | None = None
) -> tuple[Any, dict[str, Any], dict[str, torch.Tensor], TensorDictBase]:
    """Load a run directory or checkpoint and run its deterministic policy on ``episodes``
    episodes seeded ``seed``; ``config`` replaces the checkpoint's (e.g. another channel).

    Returns (run config, summary, per-episode tensors, the rollout).
    """
    from marine_rl.train import build_components  # train imports this module

    ckpt = load_checkpoint(path)
    run, _, env, algo = build_components(config or ckpt["config"], eval_episodes=episodes)
    algo.load_state_dict(ckpt["algo"])
    summary, per_episode, rollout = evaluate_policy(env, algo.policy, run.scenario_name, seed)
    return run, summary, per_episode, rollout


def _parse(argv: list[str]) -> tuple[Path, dict[str, str], str | None, dict[str, str]]:
    if not argv or "=" in argv[0]:
        raise ConfigError(
            "usage: python -m marine_rl.evaluate <run dir|checkpoint> [key=value ...]"
        )
    target, options, channel, channel_fields = Path(argv[0]), {}, None, {}
    allowed = ("episodes", "seed", "save_trajectories", "render", "tag")
    for arg in argv[1:]:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ConfigError(f"argument {arg!r} is not key=value")
        if key == "+channel":
            channel = value
        elif key.startswith("channel."):
            channel_fields[key.split(".", 1)[1]] = value
        elif key in allowed:
            options[key] = value
        else:
            raise ConfigError(
                f"{key} is not an evaluate option: allowed {', '.join(allowed)}, "
                "+channel, channel.<field>"
            )
    return target, options, channel, channel_fields


def _number(field: str, text: str, cast):
    try:
        return cast(text)
    except ValueError:
        raise ConfigError(f"{field}={text!r} must be a number") from None


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    from marine_rl.train import build_components  # train imports this module

    argv = sys.argv[1:] if argv is None else argv
    try:
        target, options, channel_name, channel_fields = _parse(argv)
        ckpt = load_checkpoint(target)
        run_dir = target if target.is_dir() else target.parent
        config = ckpt["config"]
        if channel_name is not None or channel_fields:
            channel = (
                dict(load_conf("channel", channel_name))
                if channel_name
                else dict(config["channel"] or {})
            )
            for key, value in channel_fields.items():
                channel[key] = _number(f"channel.{key}", value, float)
            config = {**config, "channel": channel}
        episodes = _number("episodes", options.get("episodes", "1000"), int)
        if episodes < 1:
            raise ConfigError(f"episodes={episodes} is out of range: allowed [1, inf)")
        seed = _number("seed", options.get("seed", str(config["experiment"]["eval_seed"] + 1)), int)
        run, _, eval_env, algo = build_components(config, eval_episodes=episodes)
        algo.load_state_dict(ckpt["algo"])
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    summary, _, rollout = evaluate_policy(eval_env, algo.policy, run.scenario_name, seed)
    summary.update(
        scenario=run.scenario_name,
        algo=run.algo["name"],
        channel=getattr(eval_env.transform[0], "name", "none"),  # mpe: no channel
        seed=seed,
        checkpoint_frames=ckpt["frames"],
    )
    tag = options.get("tag", summary["channel"])
    (run_dir / f"eval_{tag}.json").write_text(json.dumps(summary, indent=2))
    if options.get("save_trajectories", "false").lower() == "true":
        torch.save(
            {k: v for k, v in rollout.exclude("collector").to_dict().items()},
            run_dir / f"trajectories_{tag}.pt",
        )
    if options.get("render", "false").lower() == "true":
        from marine_rl.envs.render import plot_episode

        plot_episode(rollout[0], run.scenario_name, path=run_dir / f"episode_{tag}.png")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["evaluate_policy", "main"]
