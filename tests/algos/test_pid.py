"""PID baseline on both scenarios: success with the true target, chance level with a
random landmark, goals reached in collision when the ships cannot collide."""

import math

import pytest
import torch
from torchrl.envs import InitTracker, TransformedEnv

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv


def first_episode(td):
    """(index of each env's first done step, the ``next`` data there) of a rollout ``[B, T]``."""
    done = td["next", "done"].squeeze(-1)
    assert bool(done.any(-1).all())
    first = done.to(torch.uint8).argmax(-1)
    return first, td["next"][torch.arange(done.shape[0]), first]


def rollout(env, policy, steps):
    with torch.no_grad():
        return env.rollout(steps, policy, break_when_any_done=False, break_when_all_done=True)


def test_actions_in_range_full_propeller_zero_messages():
    for env in (ShipNavigationEnv(8, n_ships=2, seed=0), ShipCollisionEnv(8, n_ships=3, seed=0)):
        td = PIDPolicy(env)(env.reset())
        a = td["ships", "action"]
        assert a.shape == env.full_action_spec["ships", "action"].shape
        assert bool((a.abs() <= 1).all()) and bool((a[..., 0] == 1).all())
        assert bool((a[..., 2:] == 0).all())
        if isinstance(env, ShipNavigationEnv):
            assert torch.equal(td["speaker", "action"], torch.zeros(8, 1, env.message_dim))
    with pytest.raises(ValueError, match="target"):
        PIDPolicy(ShipNavigationEnv(2), target="nearest")
    with pytest.raises(ValueError, match="navigation"):
        PIDPolicy(ShipCollisionEnv(2), target="random")


def test_navigation_true_target_succeeds():
    env = ShipNavigationEnv(200, seed=11)
    td = rollout(env, PIDPolicy(env), env.max_steps)
    first, last = first_episode(td)
    success = last["terminated"].squeeze(-1)
    assert success.float().mean() >= 0.9  # calibrated: 1.000 over 6000 episodes
    steps = (first + 1)[success].float().mean()
    assert 10.0 <= steps <= 14.0  # the calibration target (measured 12.97, docs/scenarios.md)


def test_navigation_true_target_with_integral_term():
    env = TransformedEnv(ShipNavigationEnv(100, n_ships=2, seed=12), InitTracker())
    td = rollout(env, PIDPolicy(env.base_env, ki=0.02), 25)
    _, last = first_episode(td)
    assert last["terminated"].float().mean() >= 0.9


def test_navigation_random_landmark_is_chance_level():
    """A uniformly random landmark is the true target with probability exactly 1/M, so the number
    of such episodes K ~ Binomial(N, 1/M): |K/N − 1/M| < 4σ with σ = √(p(1−p)/N) fails with
    probability ≈ 6·10⁻⁵. Success follows K (the PID reaches its chosen landmark), plus rare
    passes through the true target on the way to another one (measured: 0.354 vs 1/3 over 6000
    episodes, +1.1σ here), so the success rate is held to the same 4σ band around 1/M."""
    N, M = 600, 3
    sigma = math.sqrt((1 / M) * (1 - 1 / M) / N)
    env = TransformedEnv(ShipNavigationEnv(N, n_landmarks=M, seed=13), InitTracker())
    pid = PIDPolicy(env.base_env, target="random", seed=14)
    chosen = []

    def policy(td):
        out = pid(td)
        if not chosen:  # the choice of every env's first episode, made at its first step
            chosen.append(pid._choice.clone())
        return out

    td = rollout(env, policy, 25)
    _, last = first_episode(td)
    target = td["speaker", "observation"][:, 0].reshape(N, 1, M).argmax(-1)  # [N, 1]
    right = chosen[0] == target
    success = last["terminated"].squeeze(-1)
    assert abs(right.float().mean() - 1 / M) < 4 * sigma
    assert success[right[:, 0]].float().mean() >= 0.95
    assert success[~right[:, 0]].float().mean() <= 0.1
    assert abs(success.float().mean() - 1 / M) < 4 * sigma


def test_collision_pid_reaches_goals_when_ships_cannot_collide():
    env = ShipCollisionEnv(200, seed=15, collision_distance=1e-6, end_on_collision=False)
    td = rollout(env, PIDPolicy(env), env.max_steps)
    first, last = first_episode(td)
    success = last["ships", "info", "reached"].all(-1)
    assert success.float().mean() >= 0.99  # calibrated: 1.000
    assert (first + 1)[success].float().mean() < 25  # well inside 40 steps (calibrated 17.1)
    assert not bool(last["ships", "info", "collided"].any())


def test_collision_pid_sailing_straight_collides_head_on():
    env = ShipCollisionEnv(100, seed=16, weight_crossing=0.0, weight_overtaking=0.0)
    td = rollout(env, PIDPolicy(env), env.max_steps)
    _, last = first_episode(td)
    assert last["ships", "info", "collided"][:, 0].float().mean() >= 0.9  # calibrated: 1.000
