"""MPE speaker–listener (mpe2 as a TorchRL env): specs and data against TorchRL's
PettingZooWrapper, seeding, metric, training."""

import json
import warnings

import numpy as np
import pytest
import torch

pytest.importorskip("mpe2")

from torchrl.envs import PettingZooWrapper, SerialEnv
from torchrl.envs.utils import check_env_specs

from marine_rl.config.run import build_run_config
from marine_rl.config.scenario import MPESpeakerListenerConfig
from marine_rl.envs import make_env
from marine_rl.envs.libs.mpe import LANDMARK_SIZE, LISTENER_SIZE, MPEBatchEnv, make_mpe2_env
from marine_rl.errors import ConfigError
from marine_rl.experiment import train
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import load_conf

SCENARIO = "mpe_speaker_listener"
DEFAULT_REACH_DISTANCE = LISTENER_SIZE + LANDMARK_SIZE  # listener size + landmark size


def make_mpe_env(fields=None, num_envs=1, seed=0):
    """The scenario's env through ``make_env`` with ``fields`` over the schema defaults."""
    return make_env({"name": SCENARIO, **(fields or {})}, num_envs=num_envs, seed=seed)


def _fixed_policy(n_envs: int, listener_dims: int = 2):
    listener = torch.tensor([0.3, -0.6] if listener_dims == 2 else [0.0, -1.0, 1.0, -1.0, 0.5])

    def policy(td):
        td.set(("speaker", "action"), torch.linspace(-1, 1, 3).expand(n_envs, 1, 3).clone())
        td.set(("listener", "action"), listener.expand(n_envs, 1, listener_dims).clone())
        return td

    return policy


def test_batched_env_specs_groups_and_dones():
    assert load_conf("scenario", SCENARIO) == {}  # the file keeps the schema's defaults
    assert MPESpeakerListenerConfig().reach_distance == pytest.approx(DEFAULT_REACH_DISTANCE)
    env = make_mpe_env(num_envs=4, seed=0)
    check_env_specs(env)
    assert isinstance(env.base_env, MPEBatchEnv)
    assert env.batch_size == (4,)
    assert env.base_env.max_steps == 25
    assert env.base_env.reach_distance == pytest.approx(DEFAULT_REACH_DISTANCE)
    assert set(env.full_action_spec.keys()) == {"speaker", "listener"}
    for g, (obs, act) in {"speaker": (3, 3), "listener": (11, 2)}.items():
        assert env.observation_spec[g, "observation"].shape == (4, 1, obs)
        spec = env.full_action_spec_unbatched[g, "action"]  # from mpe2's [0, 1]
        assert spec.shape == (1, act)
        assert torch.all(spec.space.low == -1) and torch.all(spec.space.high == 1)
    assert "state" in env.observation_spec.keys()  # MAPPO's critics
    # root dones (MADDPG's buffer reads "terminated") next to the per-group ones
    assert {"done", "terminated", "truncated", ("listener", "done")} <= set(env.done_keys)
    assert "_reset" in env.reset_keys

    rollout = env.rollout(30, _fixed_policy(4), break_when_any_done=False)
    done = rollout.get(("next", "done"))[..., 0]
    assert done[:, 24].all() and done.sum() == 4  # truncated after max_cycles, never earlier
    assert not rollout.get(("next", "terminated")).any()
    ret = rollout.get(("next", "speaker", "episode_reward"))[..., 0, 0]
    rew = rollout.get(("next", "speaker", "reward"))[..., 0, 0]
    torch.testing.assert_close(ret[:, 24], rew[:, :25].sum(1))
    torch.testing.assert_close(ret[:, 25], rew[:, 25])  # RewardSum restarted on the reset
    torch.testing.assert_close(rew, rollout.get(("next", "listener", "reward"))[..., 0, 0])


@pytest.mark.parametrize(
    ("mode", "action", "force"),
    [
        ("xy", [0.5, -0.3], [2.5, -1.5]),
        ("xy", [-1.0, 1.0], [-5.0, 5.0]),
        ("mpe", [1.0, -1.0, 1.0, 0.0, -1.0], [5.0, -2.5]),  # u = (a2 - a1, a4 - a3) in [0, 1]
    ],
)
def test_listener_action_reaches_mpe2_as_its_force(mode, action, force):
    env = make_mpe_env({"listener_action": mode}, num_envs=1, seed=0)
    check_env_specs(env)
    td = env.reset()
    td.set(("speaker", "action"), torch.zeros(1, 1, 3))
    td.set(("listener", "action"), torch.tensor([[action]]))
    env.step(td)
    listener = env.base_env._envs[0].unwrapped.world.agents[1]
    np.testing.assert_allclose(listener.action.u, force, rtol=1e-5)  # mpe2's accel 5 × (x, y)


def test_reward_is_minus_squared_listener_goal_distance():
    env = make_mpe_env(None, num_envs=2, seed=1)
    td = _fixed_policy(2)(env.reset())
    td = env.step(td)
    for i, sub in enumerate(env.base_env._envs):
        world = sub.unwrapped.world
        speaker, listener = world.agents
        gap = np.linalg.norm(listener.state.p_pos - speaker.goal_b.state.p_pos)
        reward = float(td.get(("next", "listener", "reward"))[i, 0, 0])
        assert np.sqrt(-reward) == pytest.approx(gap, rel=1e-5)


def _torchrl_reference(num_envs: int, discrete: bool) -> SerialEnv:
    """TorchRL's own mpe2 path: ``PettingZooWrapper`` envs in a ``SerialEnv``."""

    def make():
        with warnings.catch_warnings():  # "PettingZoo in TorchRL is tested using version …"
            warnings.simplefilter("ignore")
            return PettingZooWrapper(make_mpe2_env(25, discrete), return_state=True)

    return SerialEnv(num_envs, make)


@pytest.mark.parametrize("discrete", [False, True])
def test_batch_env_matches_torchrl_pettingzoo_wrapper(discrete):
    """Specs and every step's data (with the auto-resets after 25 steps) are those of TorchRL's
    ``SerialEnv(PettingZooWrapper)`` under the same seed and actions."""
    ours, ref = MPEBatchEnv(3, discrete_actions=discrete), _torchrl_reference(3, discrete)
    assert ours.full_observation_spec == ref.full_observation_spec
    assert ours.full_action_spec == ref.full_action_spec
    assert ours.full_reward_spec == ref.full_reward_spec
    assert ours.full_done_spec == ref.full_done_spec
    actions = torch.Generator().manual_seed(0)

    def policy(td):
        for g in ("speaker", "listener"):
            spec = ours.full_action_spec[g, "action"]
            if discrete:
                td.set((g, "action"), torch.randint(spec.n, spec.shape, generator=actions))
            else:
                td.set((g, "action"), torch.rand(spec.shape, generator=actions))
        return td

    rollouts = []
    for env in (ours, ref):
        env.set_seed(11)
        actions.manual_seed(0)
        rollouts.append(env.rollout(60, policy, break_when_any_done=False))
    a, b = rollouts
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    for key in b.keys(True, True):
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=str(key))
    assert a["next", "done"].sum() == 2 * 3  # both episode ends (steps 25 and 50) were reset


def test_partial_reset_draws_new_episodes_for_the_envs_reset_only():
    env = MPEBatchEnv(3)
    env.set_seed(0)
    td = env.reset()
    before = td["listener", "observation"].clone()
    td["_reset"] = torch.tensor([[True], [False], [True]])  # as a collector asks
    positions = [e.unwrapped.world.agents[1].state.p_pos.copy() for e in env._envs]
    after = env.reset(td)["listener", "observation"]
    moved = [not np.array_equal(e.unwrapped.world.agents[1].state.p_pos, p)
             for e, p in zip(env._envs, positions, strict=True)]  # fmt: skip
    assert moved == [True, False, True]  # mpe2 itself reset envs 0 and 2 only
    assert torch.equal(after[1], before[1])
    assert not torch.equal(after[0], before[0]) and not torch.equal(after[2], before[2])


def test_seed_reproducible_and_rng_state_round_trip():
    env = make_mpe_env(None, num_envs=3, seed=None)
    policy = _fixed_policy(3)
    env.set_seed(7)
    a = env.rollout(25, policy, break_when_any_done=False)
    env.set_seed(7)
    b = env.rollout(25, policy, break_when_any_done=False)
    assert (a == b).all()
    env.set_seed(8)
    c = env.rollout(25, policy, break_when_any_done=False)
    assert not torch.equal(a["listener", "observation"], c["listener", "observation"])

    state = env.base_env.rng.get_state()  # what the checkpoint stores
    d = env.rollout(25, policy, break_when_any_done=False)
    env.base_env.rng.set_state(state)
    e = env.rollout(25, policy, break_when_any_done=False)
    assert (d == e).all()


def test_metrics_target_reach():
    env = make_mpe_env(None, num_envs=4, seed=0)
    rollout = env.rollout(25, _fixed_policy(4), break_when_any_done=False)
    final = (-rollout.get(("next", "listener", "reward"))[:, 24, 0, 0]).sqrt()
    per = env.base_env.episode_metrics(rollout)
    assert per["success"].tolist() == (final < DEFAULT_REACH_DISTANCE).tolist()
    # the metric hooks read the scenario's reach_distance
    reach = float(final.median())
    scorer = make_mpe_env({"reach_distance": reach}, num_envs=4, seed=0).base_env
    assert scorer.reach_distance == reach
    per = scorer.episode_metrics(rollout)
    torch.testing.assert_close(per["final_distance"], final)
    torch.testing.assert_close(per["steps"], torch.full((4,), 25.0))
    assert per["success"].tolist() == (final < final.median()).tolist()
    summary = scorer.summarize(per)
    assert summary["episodes"] == 4 and summary["reach_distance"] == reach
    assert summary["success_rate"] == pytest.approx(float(per["success"].float().mean()))
    low, high = summary["success_ci95"]
    assert low <= summary["success_rate"] <= high
    assert summary["final_distance_mean"] == pytest.approx(float(final.mean()))


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"max_cycles": 0}, "scenario.max_cycles"),
        ({"max_cycles": 2.5}, "scenario.max_cycles"),
        ({"reach_distance": 0.0}, "scenario.reach_distance"),
        ({"reach_distance": "far"}, "scenario.reach_distance"),
        ({"n_landmarks": 4}, "scenario.n_landmarks is not a field"),
        ({"listener_action": "polar"}, "scenario.listener_action"),
        ({"integrator": "rk4"}, "scenario.integrator='rk4' is unknown: choose one of mpe2, openai"),
    ],
)
def test_bad_scenario_value_is_a_config_error(fields, match):
    scenario = {"name": SCENARIO, **fields}
    with pytest.raises(ConfigError, match=match) as err:
        build_run_config({"scenario": scenario, "algo": {"name": "maddpg"}})
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match=match):
        make_env(scenario)


def test_pid_is_refused():
    raw = {"scenario": {"name": SCENARIO}, "algo": {"name": "pid"}}
    with pytest.raises(ConfigError, match="pid") as err:
        build_run_config(raw)
    assert "\n" not in str(err.value)


def test_a_channel_is_refused():
    # the listener hears the speaker through its observation: no channel to put in between
    with pytest.raises(ConfigError, match="channel") as err:
        make_env({"name": SCENARIO}, "perfect")
    assert "\n" not in str(err.value)
    raw = {"scenario": {"name": SCENARIO}, "algo": {"name": "maddpg"}, "channel": {"name": "bsc"}}
    with pytest.raises(ConfigError, match="channel") as err:
        build_run_config(raw)
    assert "\n" not in str(err.value)
    assert build_run_config({**raw, "channel": None}).channel is None


def test_smoke_training_writes_eval_json_and_resumes(tmp_path):
    experiment = {
        "frames": 500,
        "num_envs": 4,
        "eval_interval": 500,
        "eval_episodes": 8,
        "final_eval_episodes": 8,
        "checkpoint_interval": 500,
        "progress": False,
        "threads": 1,
    }
    raw = {
        "seed": 0,
        "device": "cpu",
        "scenario": {"name": SCENARIO},
        # a small batch so that the 500 frames reach the gradient steps
        "algo": {"name": "maddpg", "batch_size": 64, "updates_per_batch": 2},
        "channel": None,
        "experiment": experiment,
    }
    summary = train(raw, tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == summary
    assert saved["scenario"] == SCENARIO and saved["episodes"] == 8
    assert 0.0 <= saved["success_rate"] <= 1.0
    assert saved["final_distance_mean"] > 0.0
    ckpt = load_checkpoint(tmp_path)
    assert ckpt["frames"] == 500
    assert len(ckpt["rng"]["env"]) == 4  # one numpy generator state per mpe2 env

    resumed = train({**raw, "experiment": {**experiment, "frames": 600}}, tmp_path)
    assert resumed["frames"] == 600
    assert load_checkpoint(tmp_path)["frames"] == 600


@pytest.mark.parametrize("discrete", [False, True])
def test_soft_one_hot_reaches_mpe2_as_its_move_and_word(discrete):
    # the 5 / 3 values of a Gumbel head (2p - 1): mpe2's Box(0, 1) gets p, its Discrete the argmax
    env = make_mpe_env({"listener_action": "mpe", "discrete_actions": discrete}, num_envs=1)
    check_env_specs(env)
    for g, n in (("speaker", 3), ("listener", 5)):
        spec = env.full_action_spec_unbatched[g, "action"]
        assert spec.shape == (1, n) and torch.all(spec.space.low == -1)
    assert env.base_env.categorical_groups == ("speaker", "listener")
    td = env.reset()
    word, move = torch.eye(3)[1], torch.eye(5)[2]  # word 1; +x
    td.set(("speaker", "action"), (2 * word - 1).view(1, 1, 3))
    td.set(("listener", "action"), (2 * move - 1).view(1, 1, 5))
    out = env.step(td)
    listener_obs = out.get(("next", "listener", "observation"))[0, 0]
    # from rest: velocity = accel 5 x u (1, 0) x dt 0.1; the message heard one-hot
    torch.testing.assert_close(listener_obs[:2], torch.tensor([0.5, 0.0]))
    torch.testing.assert_close(listener_obs[8:], word)
    raw = env.base_env._envs[0].unwrapped
    assert raw.continuous_actions is not discrete


def test_discrete_actions_need_the_five_moves():
    with pytest.raises(ConfigError, match=r"scenario.listener_action='xy'.*allowed mpe"):
        make_mpe_env({"discrete_actions": True})
    assert make_mpe_env().base_env.categorical_groups == ("speaker",)
