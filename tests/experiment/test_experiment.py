"""The orchestration layer from Python: ``Experiment``, evaluation, checkpoints, trained policies,
run loggers, and the evaluate CLI's refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

import marine_rl
from marine_rl.algos import MADDPG, Algorithm, PIDAlgorithm
from marine_rl.config.run import RunConfig
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError
from marine_rl.experiment import (
    Experiment,
    evaluate_checkpoint,
    evaluate_policy,
    load_policy,
    train,
)
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import find_model

MODELS = Path(__file__).resolve().parents[2] / "models"
TINY = {
    "frames": 200,
    "num_envs": 4,
    "eval_interval": 100,
    "eval_episodes": 6,
    "final_eval_episodes": 8,
    "checkpoint_interval": 100,
    "progress": False,
}


def raw(algo: str = "maddpg", scenario: str = "navigation", **experiment) -> dict:
    algo_cfg = {"name": algo}
    if algo in ("maddpg", "iddpg"):  # small enough for 200 frames to reach the gradient steps
        algo_cfg.update(batch_size=32, updates_per_batch=2)
    return {
        "scenario": {"name": scenario},
        "algo": algo_cfg,
        "experiment": {**TINY, **experiment},
    }


def params(algo) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in algo.policy.parameters()])


def test_experiment_builds_envs_and_algorithm_from_a_raw_config(tmp_path):
    exp = Experiment(raw(), tmp_path, eval_episodes=5)
    assert isinstance(exp.config, RunConfig) and exp.config.algo.batch_size == 32
    assert exp.config.algo.lr_actor == 2e-3  # resolved from the scenario
    assert exp.env.batch_size == (4,) and exp.eval_env.batch_size == (5,)
    assert isinstance(exp.algo, MADDPG) and isinstance(exp.algo, Algorithm)
    assert Experiment(raw(), tmp_path).eval_env.batch_size == (6,)  # experiment.eval_episodes
    # the same seed builds the same networks; the config may also come resolved
    again = Experiment(exp.config, tmp_path)
    assert torch.equal(params(exp.algo), params(again.algo))
    assert marine_rl.Experiment is Experiment and marine_rl.load_policy is load_policy
    with pytest.raises(ConfigError, match=r"experiment\.frames=0 is out of range"):
        Experiment(raw(frames=0), tmp_path)
    assert not list(tmp_path.iterdir())  # building writes nothing


def test_run_writes_its_outputs_and_resumes_from_its_checkpoint(tmp_path):
    exp = Experiment(raw(loggers=["csv"]), tmp_path)
    summary = exp.run()
    assert json.loads((tmp_path / "eval.json").read_text()) == summary
    assert summary["frames"] == 200 and summary["episodes"] == 8
    assert summary["scenario"] == "navigation" and summary["algo"] == "maddpg"
    assert (tmp_path / "config.yaml").is_file() and not (tmp_path / "tb").exists()
    scalars = tmp_path / "csv" / "scalars"
    for name in (
        "train/episode_return",
        "train/group_return/speaker",
        "eval/success_rate",
        "final/success_rate",
        "loss/loss_actor_ships",
        "perf/frames_per_s",
    ):
        assert (scalars / f"{name}.csv").is_file(), name
    ckpt = load_checkpoint(tmp_path)
    assert ckpt["frames"] == ckpt["counters"]["frames"] == 200
    assert ckpt["config"] == exp.config.to_dict()
    assert ckpt["buffer"]["size"] == len(exp.algo.buffer) == 200

    # a new experiment in the same dir resumes: a larger budget trains on from 200 frames
    more = Experiment(raw(frames=300, loggers=["csv"]), tmp_path)
    more.load_state_dict(load_checkpoint(tmp_path))
    assert torch.equal(params(more.algo), params(exp.algo))
    assert len(more.algo.buffer) == 200 and more.counters == exp.counters
    assert train(raw(frames=300, loggers=["csv"]), tmp_path)["frames"] == 300  # one more batch
    assert load_checkpoint(tmp_path)["counters"]["iterations"] == 3


def test_stop_at_success_ends_training_at_the_first_evaluation_that_reaches_it(tmp_path):
    """``experiment.stop_at_success``: the run stops after the evaluation that reaches the level
    (any success reaches 0), still writes its final evaluation, and a rerun trains no further."""
    summary = train(raw(frames=500, stop_at_success=0.0, loggers=["csv"]), tmp_path)
    assert summary["frames"] == 100  # one batch of 4 envs x 25 steps, then the evaluation
    ckpt = load_checkpoint(tmp_path)
    assert ckpt["counters"]["iterations"] == 1 and "stopped_at_success" in ckpt["counters"]
    again = train(raw(frames=500, stop_at_success=0.0, loggers=["csv"]), tmp_path)
    assert again["frames"] == 100 and load_checkpoint(tmp_path)["counters"]["iterations"] == 1
    with pytest.raises(ConfigError, match=r"experiment\.stop_at_success=1\.5 is out of range"):
        Experiment(raw(stop_at_success=1.5), tmp_path)


def test_state_dict_round_trip(tmp_path):
    exp = Experiment(raw(), tmp_path)
    with torch.no_grad():
        batch = exp.env.rollout(25, exp.algo.explore_policy, break_when_any_done=False)
    exp.algo.update(batch)
    exp.counters["frames"] = batch.numel()
    state = exp.state_dict()  # the training state; the replay buffer is not in it
    assert set(state) == {"config", "algo", "buffer", "rng", "counters", "frames"}
    assert state["buffer"] is None
    exp.run_dir.mkdir(exist_ok=True)
    saved = load_checkpoint(exp.save())  # save() writes the buffer beside the state
    assert saved["buffer"]["size"] == 100
    other = Experiment(raw(), tmp_path)
    with torch.no_grad():
        for p in other.algo.policy.parameters():
            p.zero_()
    other.load_state_dict(saved)
    assert torch.equal(params(other.algo), params(exp.algo))
    assert other.counters["frames"] == 100 and len(other.algo.buffer) == 100
    size = len(exp.algo.buffer)
    assert (other.algo.buffer.storage[:size] == exp.algo.buffer.storage[:size]).all()


def test_evaluate_is_deterministic_and_matches_evaluate_policy(tmp_path):
    exp = Experiment(raw(), tmp_path)
    a, b = exp.evaluate(episodes=12, seed=4), exp.evaluate(episodes=12, seed=4)
    assert a == b and a["episodes"] == 12
    env = make_env({"name": "navigation"}, num_envs=12, seed=4)
    summary, per_episode, rollout = evaluate_policy(env, exp.algo.policy, 4)
    assert summary == a
    assert rollout.batch_size[0] == 12 and per_episode["success"].shape == (12,)
    assert summary["success_rate"] == pytest.approx(float(per_episode["success"].float().mean()))
    # default: the final evaluation's episodes and seed (eval_seed + seed + 1)
    assert exp.evaluate() == exp.evaluate(episodes=8, seed=10_001)


def test_a_baseline_only_evaluates(tmp_path):
    exp = Experiment.from_overrides(
        ["+scenario=collision", "+algo=pid", "+experiment=smoke", "experiment.loggers=[csv]"],
        tmp_path,
    )
    assert isinstance(exp.algo, PIDAlgorithm) and not exp.algo.trainable and exp.algo.buffer is None
    summary = exp.run()
    assert summary["frames"] == 0 and summary["episodes"] == 32
    assert {"collision_rate", "success_by_encounter"} <= set(summary)
    assert not (tmp_path / "checkpoint.pt").exists()


def test_load_policy_by_model_name_and_evaluate_checkpoint():
    policy, env = load_policy("navigation_maddpg", num_envs=16, seed=3)
    assert env.batch_size == (16,)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(env.base_env.max_steps, policy)
    assert rollout["ships", "action"].abs().max() <= 1
    run, summary, per_episode, _ = evaluate_checkpoint(MODELS / "navigation_maddpg", 16, 3)
    assert run.scenario_name == "navigation" and summary["episodes"] == 16
    assert per_episode["success"].shape == (16,)
    policy, env = load_policy(MODELS / "navigation_maddpg", num_envs=16, seed=3)
    assert evaluate_policy(env, policy, 3)[0] == summary
    # another channel through the config
    config = {**load_checkpoint(find_model("navigation_maddpg"))["config"]}
    config["channel"] = {"name": "blocked"}
    run, blocked, _, _ = evaluate_checkpoint("navigation_maddpg", 16, 3, config)
    assert run.channel.name == "blocked" and blocked["episodes"] == 16


def test_bad_checkpoints_and_models_are_one_line(tmp_path):
    def message(call, *args):
        with pytest.raises(ConfigError) as err:
            call(*args)
        assert "\n" not in str(err.value)
        return str(err.value)

    assert "does not exist" in message(load_checkpoint, tmp_path / "none.pt")
    assert "does not exist" in message(load_checkpoint, tmp_path)  # a dir without checkpoint.pt
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    assert "cannot be read" in message(load_checkpoint, tmp_path / "junk.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "foreign.pt")
    assert "is not a marine_rl checkpoint" in message(load_checkpoint, tmp_path / "foreign.pt")
    text = message(find_model, "no_such_model")
    assert "neither a path nor a shipped model" in text and "collision_maddpg" in text


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "usage: python -m marine_rl.evaluate"),
        (["episodes=5"], "usage: python -m marine_rl.evaluate"),
        (["no_such_model"], "neither a path nor a shipped model"),
        (["navigation_maddpg", "episodes=0"], "episodes=0 is out of range: allowed [1, inf)"),
        (["navigation_maddpg", "episodes=many"], "episodes='many' must be an integer"),
        (["navigation_maddpg", "render=perhaps"], "render='perhaps': allowed true or false"),
        (["navigation_maddpg", "bogus=1"], "bogus"),
        (["navigation_maddpg", "+channel=morse"], "channel='morse' is unknown"),
    ],
)
def test_evaluate_cli_refuses_bad_input_in_one_line(argv, needle, tmp_path, monkeypatch, capsys):
    from marine_rl.evaluate import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert list(tmp_path.iterdir()) == []
