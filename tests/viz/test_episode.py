"""Extracting the arrays of one episode from a rollout."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from PIL import Image

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.viz import animate_episode, episode_arrays, plot_episode

ENVS = {"navigation": ShipNavigationEnv, "collision": ShipCollisionEnv}


def test_episode_arrays_follow_the_rollout(episode):
    scenario, rollout, extras = episode
    extras = {k: v for k, v in extras.items() if k != "control_dt"}
    ep = episode_arrays(rollout, scenario, **extras)
    T = rollout.shape[-1]
    n = 1 if scenario == "navigation" else 2
    assert ep.label == scenario
    assert ep.position.shape == (T + 1, n, 2) and ep.heading.shape == (T + 1, n)
    pos = rollout.get(("next", "ships", "info", "position"))[0].numpy()
    np.testing.assert_allclose(ep.position[1:], pos, rtol=1e-6)
    assert np.all(np.abs(ep.rudder) <= math.radians(35.0) + 1e-6)
    # The velocity over the ground points along the displacement between frames.
    step = np.diff(ep.position, axis=0)
    mean_velocity = 0.5 * (ep.velocity[1:] + ep.velocity[:-1])
    cos = (step * mean_velocity).sum(-1) / (
        np.linalg.norm(step, axis=-1) * np.linalg.norm(mean_velocity, axis=-1)
    )
    assert np.all(cos > 0.9)
    if scenario == "navigation":
        assert ep.landmarks.shape == (3, 2) and ep.targets.tolist() == extras["targets"].tolist()
        onehot = rollout.get(("speaker", "observation"))[0, 0, 0].numpy()
        assert ep.targets[0] == int(onehot.argmax())  # inferred from the speaker when not given
        assert ep.goals is None and ep.closest_approach() is None
    else:
        assert ep.goals.shape == (2, 2) and ep.closest_approach() is not None
        assert ep.landmarks is None and ep.targets is None


def test_batched_rollout_and_env_index(tmp_path):
    env = ShipNavigationEnv(num_envs=3, seed=0)
    with torch.no_grad():
        rollout = env.rollout(4, PIDPolicy(env))
    eps = [episode_arrays(rollout, env_index=i) for i in range(3)]
    assert eps[0].targets is not None and eps[0].label is None
    want = rollout.get(("next", "ships", "info", "heading"))[2].numpy()
    np.testing.assert_allclose(eps[2].heading[1:], want)
    plot_episode(rollout, "navigation", tmp_path / "b.png", env_index=2, landmarks=env.landmarks[2])
    assert (tmp_path / "b.png").is_file()
    with pytest.raises(ValueError, match="env_index"):
        episode_arrays(rollout, env_index=3)


@pytest.mark.parametrize("scenario", list(ENVS))
def test_episode_ends_at_the_first_done(scenario, tmp_path):
    env = ENVS[scenario](num_envs=2, seed=1)
    with torch.no_grad():
        rollout = env.rollout(2 * env.max_steps, PIDPolicy(env), break_when_any_done=False)
    done = rollout.get(("next", "done"))[..., 0]
    for i in range(2):
        end = int(done[i].nonzero()[0, 0])  # the last step of the first episode
        assert end + 1 < rollout.shape[-1]  # the rollout goes on with a new episode
        ep = episode_arrays(rollout, scenario, env_index=i)
        assert ep.n_frames == end + 2  # the start, then the steps up to the first done
        last = rollout.get(("next", "ships", "info", "position"))[i, end].numpy()
        np.testing.assert_allclose(ep.position[-1], last)
        if scenario == "collision":  # the goals of the first episode, not of the next
            goal = rollout.get(("ships", "info", "goal"))[i, 0].numpy()
            np.testing.assert_allclose(ep.goals, goal)
    fig = plot_episode(rollout, scenario, env_index=1, dpi=40)
    assert fig.axes[0].get_title().split(": ")[1].startswith(f"{ep.n_frames - 1} steps")
    gif = animate_episode(rollout, scenario, tmp_path / "cut.gif", env_index=1, dpi=30, size=2.0)
    with Image.open(gif) as im:
        assert im.n_frames == ep.n_frames


def test_rollout_without_ship_info_is_refused(episode):
    scenario, rollout, _ = episode
    with pytest.raises(ValueError, match="ships"):
        episode_arrays(rollout.exclude(("ships", "info"), ("next", "ships", "info")), scenario)
