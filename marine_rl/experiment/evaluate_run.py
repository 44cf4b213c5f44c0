"""What ``python -m marine_rl.evaluate`` does once its options are valid: load, score, write."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from marine_rl.config.run import EvaluateConfig
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.experiment.evaluation import evaluate_policy, marl_eval_json
from marine_rl.experiment.policy import policy_from_checkpoint
from marine_rl.resources import find_model
from marine_rl.viz import plot_episode


def _with_channel(config: dict[str, Any], channel: dict[str, Any] | None) -> dict[str, Any]:
    """The run config under another channel: a whole one (with ``name``) or field changes."""
    if channel is None:
        return config
    if "name" not in channel:
        if config["channel"] is None:
            return {**config, "channel": channel}
        channel = {**config["channel"], **channel}
    return {**config, "channel": channel}


def evaluate_run(options: EvaluateConfig, channel: dict[str, Any] | None, out: Path) -> dict:
    """Score the target on ``options.episodes`` episodes; write the JSON files (and the
    trajectories and a rendered episode when asked) to ``out``; return the summary."""
    ckpt = load_checkpoint(find_model(options.target))
    config = _with_channel(ckpt["config"], channel)
    seed = options.seed
    if seed is None:
        seed = config["experiment"]["eval_seed"] + config["seed"] + 1
    policy, env, run = policy_from_checkpoint(ckpt, options.episodes, seed, config)
    summary, per_episode, rollout = evaluate_policy(env, policy, seed)
    channel_name = run.channel.name if run.channel is not None else "none"
    summary.update(
        scenario=run.scenario_name,
        algo=run.algo.name,
        channel=channel_name,
        seed=seed,
        checkpoint_frames=ckpt["frames"],
    )
    tag = options.tag or channel_name
    (out / f"eval_{tag}.json").write_text(json.dumps(summary, indent=2))
    meta = {"scenario": run.scenario_name, "algo": run.algo.name, "seed": run.seed}
    marl = marl_eval_json(summary, per_episode, rollout, {**meta, "frames": ckpt["frames"]})
    (out / f"eval_{tag}_marl_eval.json").write_text(json.dumps(marl))
    if options.save_trajectories:
        torch.save(rollout.exclude("collector").to_dict(), out / f"trajectories_{tag}.pt")
    if options.render:
        plot_episode(rollout[0], run.scenario_name, path=out / f"episode_{tag}.png")
    return summary
