"""PettingZoo ParallelEnv view of the ship envs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.spaces import Box
from pettingzoo.test import parallel_api_test

from marine_rl.comm import AWGNChannel, BlockedChannel
from marine_rl.envs.libs.pettingzoo import ShipParallelEnv


@pytest.mark.parametrize(
    ("scenario", "kwargs"),
    [("navigation", {}), ("navigation", {"n_ships": 2}), ("collision", {})],
)
def test_parallel_api(scenario, kwargs):
    env = ShipParallelEnv(scenario, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=100)
    api_warnings = [w for w in caught if "pettingzoo" in w.filename]
    assert not api_warnings, [str(w.message) for w in api_warnings]


def test_agents_and_spaces():
    nav = ShipParallelEnv("navigation", n_ships=2)
    assert nav.possible_agents == ["speaker_0", "ship_0", "ship_1"]
    assert nav.metadata["is_parallelizable"] and "rgb_array" in nav.metadata["render_modes"]
    base = nav.base_env
    assert nav.observation_space("ship_0").shape == (base.ship_obs_dim + base.message_dim,)
    assert nav.observation_space("speaker_0").shape == (2 * base.n_landmarks,)
    assert nav.action_space("speaker_0").shape == (base.message_dim,)
    assert nav.action_space("ship_1").shape == (2,)
    col = ShipParallelEnv("collision", n_ships=3, message_dim=2)
    assert col.possible_agents == ["ship_0", "ship_1", "ship_2"]
    assert col.observation_space("ship_2").shape == (11 + 2 * 2,)
    assert col.action_space("ship_2").shape == (2 + 2,)
    for env in (nav, col):
        for agent in env.possible_agents:
            space = env.action_space(agent)
            assert isinstance(space, Box) and space.dtype == np.float32
            assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
            assert env.observation_space(agent) is env.observation_space(agent)
            assert env.action_space(agent) is env.action_space(agent)


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_spaces_contain_a_whole_episode(scenario):
    env = ShipParallelEnv(scenario)
    obs, infos = env.reset(seed=1)
    assert env.state() in env.state_space
    steps = 0
    while env.agents:
        for agent, o in obs.items():
            assert o.dtype == np.float32
            assert o in env.observation_space(agent), agent
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        steps += 1
        assert set(rewards) == set(terms) == set(truncs) == set(env.possible_agents)
        assert len(set(rewards.values())) == 1  # team reward
        assert env.state() in env.state_space
    assert steps <= env.base_env.max_steps
    assert all(terms.values()) or all(truncs.values())
    assert "position" in infos["ship_0"] and infos["ship_0"]["position"].shape == (2,)


def _episode(env, seed, n_steps=8):
    obs, _ = env.reset(seed=seed)
    trace = [np.concatenate([obs[a] for a in env.possible_agents])]
    rng = np.random.default_rng(0)
    for _ in range(n_steps):
        if not env.agents:
            break
        actions = {
            a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents
        }
        obs, rewards, *_ = env.step(actions)
        trace.append(np.concatenate([obs[a] for a in env.possible_agents]))
        trace.append(np.array([rewards[a] for a in env.possible_agents]))
    return trace


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_seeded_reset_is_deterministic(scenario):
    env = ShipParallelEnv(scenario)
    first = _episode(env, seed=7)
    _episode(env, seed=3)  # something else in between
    again = _episode(env, seed=7)
    other = _episode(ShipParallelEnv(scenario), seed=8)
    assert len(first) == len(again)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], other[0])
    env.reset(seed=11)
    sample = env.action_space("ship_0").sample()
    env.reset(seed=11)
    np.testing.assert_array_equal(sample, env.action_space("ship_0").sample())


def test_ship_observation_is_observation_then_message():
    env = ShipParallelEnv("navigation")
    obs, _ = env.reset(seed=0)
    dim = env.base_env.ship_obs_dim
    np.testing.assert_array_equal(obs["ship_0"][dim:], 0.0)  # nothing received after a reset
    message = np.array([0.25, -0.5], dtype=np.float32)
    obs, *_ = env.step({"speaker_0": message, "ship_0": np.zeros(2, np.float32)})
    np.testing.assert_allclose(obs["ship_0"][dim:], message)  # heard one step later
    torch_obs = env._td["ships"]["observation"][0, 0].numpy()
    np.testing.assert_array_equal(obs["ship_0"][:dim], torch_obs)


def test_collision_messages_reach_the_other_ship():
    env = ShipParallelEnv("collision")
    env.reset(seed=0)
    a0 = np.array([1.0, 0.0, 0.1, 0.2, 0.3], np.float32)
    a1 = np.array([1.0, 0.0, -0.1, -0.2, -0.3], np.float32)
    obs, *_ = env.step({"ship_0": a0, "ship_1": a1})
    np.testing.assert_allclose(obs["ship_0"][11:], a1[2:])
    np.testing.assert_allclose(obs["ship_1"][11:], a0[2:])


def test_channels_apply_to_the_received_message():
    env = ShipParallelEnv("navigation", channel=BlockedChannel())
    env.reset(seed=0)
    obs, *_ = env.step({"speaker_0": np.ones(2, np.float32), "ship_0": np.zeros(2, np.float32)})
    np.testing.assert_array_equal(obs["ship_0"][env.base_env.ship_obs_dim :], 0.0)

    noisy = ShipParallelEnv("collision", channel=AWGNChannel(snr_db=0.0))
    assert np.all(np.isinf(noisy.observation_space("ship_0").high[11:]))  # unbounded after noise
    obs, _ = noisy.reset(seed=0)
    for _ in range(3):
        obs, *_ = noisy.step({a: noisy.action_space(a).sample() for a in noisy.agents})
        assert all(obs[a] in noisy.observation_space(a) for a in obs)
    # a ship hearing three ships: each message is normalised alone (noiseless here)
    fleet = ShipParallelEnv("collision", n_ships=4, channel=AWGNChannel(sigma2=0.0))
    assert fleet.env.transform.message_dim == 3


def test_episode_end_and_bad_input():
    env = ShipParallelEnv("navigation", max_steps=3)
    env.reset(seed=0)
    zero = {"speaker_0": np.zeros(2, np.float32), "ship_0": np.zeros(2, np.float32)}
    for _ in range(3):
        _, _, terms, truncs, _ = env.step(zero)
    assert env.agents == [] and all(truncs.values()) and not any(terms.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step(zero)
    env.reset()
    with pytest.raises(ValueError, match="missing"):
        env.step({"ship_0": np.zeros(2, np.float32)})
    with pytest.raises(ValueError, match="shape"):
        env.step({"speaker_0": np.zeros(3, np.float32), "ship_0": np.zeros(2, np.float32)})
    with pytest.raises(ValueError, match="non-finite"):
        env.step({"speaker_0": np.zeros(2, np.float32), "ship_0": np.full(2, np.nan, np.float32)})
    with pytest.raises(ValueError, match="scenario"):
        ShipParallelEnv("racing")
    with pytest.raises(ValueError, match="render_mode"):
        ShipParallelEnv("navigation", render_mode="human")
    with pytest.raises(ValueError, match="num_envs"):
        ShipParallelEnv("navigation", num_envs=4)


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_render_rgb_array(scenario):
    env = ShipParallelEnv(scenario, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    env.step({a: env.action_space(a).sample() for a in env.agents})
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[-1] == 3
    assert image.shape == first.shape and image.std() > 0
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert ShipParallelEnv("navigation").render() is None
