"""The VMAS twin of speaker–listener: specs, the same task as mpe2, seeding, training."""

import json

import pytest
import torch

pytest.importorskip("vmas")
pytest.importorskip("mpe2")

from torchrl.envs.utils import check_env_specs

from marine_rl.envs import make_env
from marine_rl.envs.libs.mpe import LANDMARK_SIZE, LISTENER_SIZE
from marine_rl.envs.libs.vmas import LANDMARK_COLOURS, VmasSpeakerListenerEnv
from marine_rl.experiment import train
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import load_conf

SCENARIO = "vmas_speaker_listener"


def make_vmas_env(fields=None, num_envs=1, seed=0):
    return make_env({"name": SCENARIO, **(fields or {})}, num_envs=num_envs, seed=seed)


def _random_policy(n_envs: int, listener_dims: int, seed: int = 0):
    g = torch.Generator().manual_seed(seed)

    def policy(td):
        td.set(("speaker", "action"), torch.rand(n_envs, 1, 3, generator=g) * 2 - 1)
        td.set(("listener", "action"), torch.rand(n_envs, 1, listener_dims, generator=g) * 2 - 1)
        return td

    return policy


def test_specs_groups_and_dones_as_the_mpe_scenario():
    assert load_conf("scenario", SCENARIO) == {}
    env = make_vmas_env(num_envs=6)
    mpe = make_env({"name": "mpe_speaker_listener"}, num_envs=6, seed=0)
    check_env_specs(env)
    assert isinstance(env.base_env, VmasSpeakerListenerEnv)
    assert env.batch_size == (6,) and env.base_env.max_steps == 25
    assert env.base_env.reach_distance == pytest.approx(LISTENER_SIZE + LANDMARK_SIZE)
    for g in ("speaker", "listener"):  # the same keys and shapes as the mpe2 scenario
        for spec in ("observation_spec", "full_action_spec"):
            key = (g, "observation") if spec == "observation_spec" else (g, "action")
            assert getattr(env, spec)[key].shape == getattr(mpe, spec)[key].shape
        assert torch.all(env.full_action_spec[g, "action"].space.low == -1)
    assert env.observation_spec["state"].shape == mpe.observation_spec["state"].shape == (6, 14)
    assert {"done", "terminated", "truncated"} <= set(env.done_keys)

    rollout = env.rollout(30, _random_policy(6, 2), break_when_any_done=False)
    done = rollout.get(("next", "done"))[..., 0]
    assert done[:, 24].all() and done.sum() == 6  # truncated after max_cycles
    assert rollout.get(("next", "truncated"))[:, 24].all()
    assert not rollout.get(("next", "terminated")).any()
    state = rollout.get("state")[:, 0]
    obs = [rollout.get((g, "observation"))[:, 0, 0] for g in ("speaker", "listener")]
    torch.testing.assert_close(state, torch.cat(obs, -1))  # speaker first, as mpe2's state()


def test_goal_per_env_redrawn_each_episode_and_reward_minus_squared_distance():
    env = make_vmas_env(num_envs=64, seed=0)
    rollout = env.rollout(50, _random_policy(64, 2), break_when_any_done=False)
    colours = torch.tensor(LANDMARK_COLOURS)
    speaker = rollout.get(("speaker", "observation"))[:, :, 0]  # [E, T, 3]
    goal = (speaker.unsqueeze(-2) == colours).all(-1).float().argmax(-1)  # [E, T]
    assert torch.all((speaker.unsqueeze(-2) == colours).all(-1).any(-1))  # a landmark's colour
    first, second = goal[:, 0], goal[:, 25]
    assert len(first.unique()) == 3  # not one goal for the whole batch (VMAS's own scenario)
    assert torch.all(goal[:, :25] == first[:, None])  # fixed within the episode
    assert (first != second).float().mean() > 0.4  # redrawn at the reset (2/3 expected)
    # reward: -||p_listener - p_goal||^2 from the listener's relative landmark positions
    nxt = rollout.get(("next", "listener", "observation"))[:, :, 0]
    relative = nxt[..., 2:8].unflatten(-1, (3, 2))
    gap = relative.gather(-2, goal[..., None, None].expand(-1, -1, 1, 2)).squeeze(-2)
    reward = rollout.get(("next", "listener", "reward"))[..., 0, 0]
    torch.testing.assert_close(reward, -gap.square().sum(-1))
    speaker_reward = rollout.get(("next", "speaker", "reward"))[..., 0, 0]
    torch.testing.assert_close(speaker_reward, reward)


@pytest.mark.parametrize(("mode", "dims"), [("xy", 2), ("mpe", 5)])
def test_listener_moves_and_hears_as_in_mpe2(mode, dims):
    # velocities do not depend on positions: the same actions give the same velocity sequence
    # on both simulators when the physics, the force scale and the action mapping agree
    fields = {"listener_action": mode}
    vmas_env = make_vmas_env(fields, num_envs=3, seed=0)
    mpe_env = make_env({"name": "mpe_speaker_listener", **fields}, num_envs=3, seed=0)
    a = vmas_env.rollout(10, _random_policy(3, dims, seed=1), break_when_any_done=False)
    b = mpe_env.rollout(10, _random_policy(3, dims, seed=1), break_when_any_done=False)
    for td in (a, b):
        assert td.get(("next", "listener", "observation")).shape == (3, 10, 1, 11)
    vel_a, vel_b = (td.get(("next", "listener", "observation"))[..., 0, :2] for td in (a, b))
    torch.testing.assert_close(vel_a, vel_b, atol=1e-5, rtol=1e-5)
    # the speaker's message m in [-1, 1] is heard as (m + 1) / 2, as mpe2's Box(0, 1)
    heard = a.get(("next", "listener", "observation"))[..., 0, 8:]
    torch.testing.assert_close(heard, (a.get(("speaker", "action"))[..., 0, :] + 1) / 2)
    expected = ("speaker", "listener") if mode == "mpe" else ("speaker",)
    assert vmas_env.base_env.categorical_groups == expected


@pytest.mark.parametrize("integrator", ["mpe2", "openai"])
def test_the_listener_moves_one_step_later_on_mpe2_unless_openai_integrates(integrator):
    """mpe2 moves positions with the previous step's velocity (PettingZoo #965); openai's MPE
    and VMAS with the new one: under the same actions the listener's displacements (read from
    a landmark's relative position) agree with ``integrator=openai`` and lag by one step on
    mpe2's own."""
    vmas_env = make_vmas_env(num_envs=3, seed=0)
    mpe_env = make_env(
        {"name": "mpe_speaker_listener", "integrator": integrator}, num_envs=3, seed=0
    )
    shifts = []
    for env in (vmas_env, mpe_env):
        td = env.rollout(10, _random_policy(3, 2, seed=1), break_when_any_done=False)
        before = td.get(("listener", "observation"))[..., 0, 2:4]
        after = td.get(("next", "listener", "observation"))[..., 0, 2:4]
        shifts.append(before - after)  # the listener's displacement [3, 10, 2]
    twin, mpe = shifts
    assert float(twin.abs().min()) > 0.0
    if integrator == "openai":
        torch.testing.assert_close(mpe, twin, atol=1e-5, rtol=1e-5)
    else:
        torch.testing.assert_close(mpe[:, 0], torch.zeros_like(mpe[:, 0]))  # starts at rest
        torch.testing.assert_close(mpe[:, 1:], twin[:, :-1], atol=1e-5, rtol=1e-5)


def test_seed_reproducible_and_rng_state_round_trip():
    env = make_vmas_env(num_envs=4, seed=None)
    policy = _random_policy(4, 2)
    env.set_seed(3)
    a = env.rollout(25, policy, break_when_any_done=False)
    env.set_seed(3)
    b = env.rollout(25, _random_policy(4, 2), break_when_any_done=False)
    assert (a == b).all()
    env.set_seed(4)
    c = env.rollout(25, _random_policy(4, 2), break_when_any_done=False)
    assert not torch.equal(a["listener", "observation"], c["listener", "observation"])
    state = env.base_env.rng.get_state()  # what the checkpoint stores
    d = env.reset()
    env.base_env.rng.set_state(state)
    e = env.reset()
    assert torch.equal(d["listener", "observation"], e["listener", "observation"])
    # each env draws from its own generator: seeding another (an evaluation env) leaves this
    # one's episodes alone (VMAS's own RNG state is one per process)
    env.base_env.rng.set_state(state)
    make_vmas_env(num_envs=4, seed=3).reset()
    f = env.reset()
    assert torch.equal(d["listener", "observation"], f["listener", "observation"])


def test_metrics_match_the_mpe_scenario():
    env = make_vmas_env(num_envs=16)
    rollout = env.rollout(25, _random_policy(16, 2), break_when_any_done=False)
    per_episode = env.base_env.episode_metrics(rollout)
    final = rollout.get(("next", "listener", "reward"))[:, 24, 0, 0].neg().sqrt()
    torch.testing.assert_close(per_episode["final_distance"], final)
    assert torch.equal(per_episode["success"], final < LISTENER_SIZE + LANDMARK_SIZE)
    summary = env.base_env.summarize(per_episode)
    mpe = make_env({"name": "mpe_speaker_listener"}, num_envs=2, seed=0).base_env
    assert set(summary) == set(mpe.summarize(mpe.episode_metrics(rollout)))


@pytest.mark.parametrize(
    "algo",
    [
        {"name": "maddpg", "batch_size": 64, "updates_per_batch": 2},
        {"name": "iddpg", "batch_size": 64, "action_head": "gumbel", "updates_per_batch": 2},
        {"name": "mappo", "minibatch_size": 50, "epochs": 1},
        {"name": "ippo", "minibatch_size": 50, "epochs": 1},
    ],
)
def test_smoke_training_writes_eval_json_and_resumes(tmp_path, algo):
    experiment = {
        "frames": 400,
        "num_envs": 8,
        "eval_interval": 400,
        "eval_episodes": 8,
        "final_eval_episodes": 16,
        "checkpoint_interval": 400,
        "progress": False,
        "threads": 1,
    }
    raw = {
        "seed": 0,
        "scenario": {"name": SCENARIO, "listener_action": "mpe"},
        "algo": algo,
        "channel": None,
        "experiment": experiment,
    }
    summary = train(raw, tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == summary and saved["scenario"] == SCENARIO and saved["episodes"] == 16
    assert 0.0 <= saved["success_rate"] <= 1.0 and saved["final_distance_mean"] > 0.0
    assert load_checkpoint(tmp_path)["frames"] == 400
    resumed = train({**raw, "experiment": {**experiment, "frames": 600}}, tmp_path)
    assert resumed["frames"] == 600
