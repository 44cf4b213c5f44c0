"""What ``python -m marine_rl.evaluate`` does once its options are valid: load, score, write."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from marine_rl.config.run import EvaluateConfig, RunConfig, build_run_config, upgrade_saved
from marine_rl.errors import ConfigError
from marine_rl.experiment.cases import cases_table, evaluate_cases
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.experiment.evaluation import evaluate_policy, marl_eval_json
from marine_rl.experiment.policy import policy_from_checkpoint
from marine_rl.maritime.safety import attach_safety_filter
from marine_rl.resources import find_model
from marine_rl.viz import plot_cases, plot_episode


def _with_channel(config: dict[str, Any], channel: dict[str, Any] | None) -> dict[str, Any]:
    """The run config under another channel: a whole one (with ``name``) or field changes."""
    if channel is None:
        return config
    if "name" not in channel:
        if config["channel"] is None:
            return {**config, "channel": channel}
        channel = {**config["channel"], **channel}
    return {**config, "channel": channel}


def _with_scenario(config: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """The run config with ``changes`` to its scenario's fields (``scenario.<field>=…``)."""
    if not changes:
        return config
    if "name" in changes and changes["name"] != config["scenario"]["name"]:
        raise ConfigError(
            f"scenario.name={changes['name']!r}: allowed {config['scenario']['name']!r} (the "
            "scenario the policy was trained on; change its fields instead)"
        )
    if "n_ships" in changes and "fleet_sizes" not in changes:
        changes = {**changes, "fleet_sizes": None}  # exactly that many ships, not the mix
    if changes.get("n_ships", 3) <= 2:  # two ships meet in no ring
        rings = {"ring_slow_prob": 0.0, "ring_overtaking_prob": 0.0}
        changes = {**rings, **changes}
    return {**config, "scenario": {**config["scenario"], **changes}}


def _safety(options: EvaluateConfig, run: RunConfig) -> tuple[float, float] | None:
    """(trigger distance [L], horizon [s]) of the asked safety filter; None without one."""
    if options.safety == "none":
        return None
    if run.scenario_name != "collision":
        raise ConfigError(
            f"safety={options.safety!r} steers collision ships; allowed 'none' for scenario "
            f"{run.scenario_name!r}"
        )
    distance = options.safety_distance
    return (run.scenario.safe_distance if distance is None else distance), options.safety_horizon


def _safety_summary(options: EvaluateConfig, safety: tuple[float, float], share: float) -> dict:
    """The filter's entry in the evaluation JSON: its settings and the share it steered."""
    return {
        "filter": options.safety,
        "distance_L": safety[0],
        "horizon_s": safety[1],
        "override_share": share,
    }


def _evaluate_file(options, ckpt, config, seed: int, out: Path) -> dict:
    """The per-case evaluation on ``config``'s scenario file: table on stdout, JSON (and the
    cases' figure when asked) in ``out``."""
    run = build_run_config(upgrade_saved(config))  # the changes are valid before anything runs
    safety = _safety(options, run)
    summary, episodes = evaluate_cases(ckpt, config, options.episodes_per_case, seed, safety)
    if safety is not None:
        summary["safety"] = _safety_summary(options, safety, summary.pop("override_share"))
    summary.update(
        safe_distance_L=run.scenario.safe_distance,
        algo=run.algo.name,
        seed=seed,
        checkpoint_frames=ckpt["frames"],
    )
    print(cases_table(summary))
    tag = options.tag or Path(str(summary["scenario_file"])).stem
    tag += "" if options.tag or safety is None else f"_{options.safety}"
    (out / f"eval_{tag}.json").write_text(json.dumps(summary, indent=2))
    if options.render and episodes:
        plot_cases(episodes, summary["cases"], path=out / f"cases_{tag}.png")
    return summary


def evaluate_run(
    options: EvaluateConfig,
    channel: dict[str, Any] | None,
    out: Path,
    scenario: dict[str, Any] | None = None,
) -> dict:
    """Score the target on ``options.episodes`` episodes (or, with ``scenario.file``, on the
    file's cases); write the JSON files (and the trajectories and a rendered episode when
    asked) to ``out``; return the summary."""
    ckpt = load_checkpoint(find_model(options.target))
    config = _with_scenario(_with_channel(ckpt["config"], channel), scenario or {})
    seed = options.seed
    if seed is None:
        seed = config["experiment"]["eval_seed"] + config["seed"] + 1
    if config["scenario"].get("file") is not None:
        return _evaluate_file(options, ckpt, config, seed, out)
    safety = _safety(options, build_run_config(upgrade_saved(config)))  # before the env is built
    policy, env, run = policy_from_checkpoint(ckpt, options.episodes, seed, config)
    if safety is not None:
        steering = attach_safety_filter(env, *safety)
    summary, per_episode, rollout = evaluate_policy(env, policy, seed)
    if safety is not None:
        summary["safety"] = _safety_summary(options, safety, steering.override_share)
    channel_name = run.channel.name if run.channel is not None else "none"
    summary.update(
        scenario=run.scenario_name,
        algo=run.algo.name,
        channel=channel_name,
        seed=seed,
        checkpoint_frames=ckpt["frames"],
    )
    tag = options.tag or channel_name + ("" if safety is None else f"_{options.safety}")
    (out / f"eval_{tag}.json").write_text(json.dumps(summary, indent=2))
    meta = {"scenario": run.scenario_name, "algo": run.algo.name, "seed": run.seed}
    marl = marl_eval_json(summary, per_episode, rollout, {**meta, "frames": ckpt["frames"]})
    (out / f"eval_{tag}_marl_eval.json").write_text(json.dumps(marl))
    if options.save_trajectories:
        torch.save(rollout.exclude("collector").to_dict(), out / f"trajectories_{tag}.pt")
    if options.render:
        plot_episode(rollout[0], run.scenario_name, path=out / f"episode_{tag}.png")
    return summary
