"""The worked example of docs/extending.md: a scenario added by one file and one registry line."""

import importlib.util
import sys
from pathlib import Path

import pytest
from torchrl.envs.utils import check_env_specs

from marine_rl.algos import PIDPolicy
from marine_rl.config.registry import SCENARIOS
from marine_rl.envs import make_env
from marine_rl.experiment import Experiment, evaluate_policy

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "goal_run.py"


@pytest.fixture(scope="module")
def goal_run():
    spec = importlib.util.spec_from_file_location("goal_run", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["goal_run"] = module  # the registry entry names its env as "goal_run:GoalRunEnv"
    spec.loader.exec_module(module)
    yield module
    SCENARIOS.pop("goal_run")
    sys.modules.pop("goal_run")


def test_registered_scenario_builds_and_the_pid_reaches_its_goals(goal_run):
    env = make_env({"name": "goal_run", "n_ships": 2}, num_envs=32, seed=0)
    check_env_specs(env)
    summary, _, _ = evaluate_policy(env, PIDPolicy(env.base_env), seed=3)
    assert summary["episodes"] == 32
    assert summary["success_rate"] >= 0.9  # goals 40 m ahead within ±30°: straight sailing


def test_registered_scenario_trains_through_the_experiment(goal_run, tmp_path):
    experiment = {"frames": 800, "num_envs": 8, "eval_interval": 800, "eval_episodes": 8}
    experiment.update(final_eval_episodes=16, progress=False)
    raw = {"scenario": {"name": "goal_run"}, "algo": {"name": "maddpg"}, "experiment": experiment}
    summary = Experiment(raw, tmp_path).run()
    assert summary["scenario"] == "goal_run" and summary["episodes"] == 16
    assert (tmp_path / "eval.json").is_file() and (tmp_path / "checkpoint.pt").is_file()
