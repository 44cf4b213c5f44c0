"""Headless rendering of episodes (SPEC E3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from matplotlib import animation
from PIL import Image, ImageSequence

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.envs.render import (
    animate_episode,
    episode_arrays,
    episode_from_env,
    hull_outline,
    plot_episode,
)

ENVS = {"navigation": ShipNavigationEnv, "collision": ShipCollisionEnv}


@pytest.fixture(scope="module", params=list(ENVS))
def episode(request):
    env = ENVS[request.param](num_envs=1, seed=1)
    rollout, extras = episode_from_env(env)
    return request.param, rollout, extras


def test_png_and_gif_of_an_episode(episode, tmp_path):
    scenario, rollout, extras = episode
    png, gif = tmp_path / f"{scenario}.png", tmp_path / f"{scenario}.gif"
    fig = plot_episode(rollout, scenario, png, dpi=80, **extras)
    assert fig.axes and fig.axes[0].get_xlabel().startswith("y (east)")
    with Image.open(png) as im:
        im.verify()
    with Image.open(png) as im:
        assert im.format == "PNG" and 300 <= min(im.size) and max(im.size) <= 2000
    assert 5_000 < png.stat().st_size < 1_500_000
    animate_episode(rollout, scenario, gif, dpi=50, size=4.0, **extras)
    with Image.open(gif) as im:
        assert im.format == "GIF"
        frames = sum(1 for _ in ImageSequence.Iterator(im))
    assert frames == rollout.shape[-1] + 1 > 1  # the start, then one frame per step
    assert gif.stat().st_size < 1_500_000


def test_episode_arrays_follow_the_rollout(episode):
    scenario, rollout, extras = episode
    extras = {k: v for k, v in extras.items() if k != "control_dt"}
    ep = episode_arrays(rollout, scenario, **extras)
    T = rollout.shape[-1]
    n = 1 if scenario == "navigation" else 2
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
    else:
        assert ep.goals.shape == (2, 2) and ep.closest_approach() is not None


def test_batched_rollout_and_env_index(tmp_path):
    env = ShipNavigationEnv(num_envs=3, seed=0)
    with torch.no_grad():
        rollout = env.rollout(4, PIDPolicy(env))
    eps = [episode_arrays(rollout, "navigation", env_index=i) for i in range(3)]
    assert eps[0].targets is not None
    want = rollout.get(("next", "ships", "info", "heading"))[2].numpy()
    np.testing.assert_allclose(eps[2].heading[1:], want)
    plot_episode(rollout, "navigation", tmp_path / "b.png", env_index=2, landmarks=env.landmarks[2])
    assert (tmp_path / "b.png").is_file()
    with pytest.raises(ValueError, match="env_index"):
        episode_arrays(rollout, "navigation", env_index=3)


def test_hull_and_rudder_bar_orientation():
    from matplotlib.figure import Figure

    from marine_rl.envs.render import _draw_ship

    ep = episode_arrays(
        ShipNavigationEnv(num_envs=1, seed=0).rollout(1, PIDPolicy(ShipNavigationEnv())),
        "navigation",
    )
    ep.heading[:] = math.pi / 2  # heading east: bow to +y (right), starboard to -x (down)
    ep.rudder[:] = math.radians(30.0)  # starboard rudder
    ax = Figure().add_subplot()
    hull, bar, *_ = _draw_ship(ax, ep, 0, 0)
    xy = hull.get_xy()
    x0, y0 = ep.position[0, 0, 1], ep.position[0, 0, 0]
    assert xy[:, 0].max() == pytest.approx(x0 + 3.5, abs=1e-6)  # stem 3.5 m east
    east, north = bar.get_data()
    assert east[1] < east[0] and north[1] < y0 - 0.1  # trailing edge aft and to starboard


def test_hull_outline_is_the_real_size():
    outline = hull_outline(7.0, 1.27)
    np.testing.assert_allclose(outline[:, 0].max() - outline[:, 0].min(), 7.0)
    np.testing.assert_allclose(outline[:, 1].max() - outline[:, 1].min(), 1.27)
    assert outline[np.argmax(outline[:, 0]), 1] == 0.0  # pointed bow on the centre line


def test_bad_input(episode, tmp_path):
    scenario, rollout, extras = episode
    with pytest.raises(ValueError, match="scenario"):
        plot_episode(rollout, "racing")
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        animate_episode(rollout, scenario, tmp_path / "x.avi", **extras)
    if not animation.writers.is_available("ffmpeg"):
        with pytest.raises(RuntimeError, match="ffmpeg"):
            animate_episode(rollout, scenario, tmp_path / "x.mp4", **extras)
        assert not (tmp_path / "x.mp4").exists()
    with pytest.raises(ValueError, match="ships"):
        plot_episode(rollout.exclude(("ships", "info"), ("next", "ships", "info")), scenario)
