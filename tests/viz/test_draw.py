"""Drawing primitives: hull, rudder bar, what the background shows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.viz import episode_arrays, hull_outline
from marine_rl.viz.draw import draw_background, draw_ship, shows_domains


def test_hull_and_rudder_bar_orientation():
    env = ShipNavigationEnv(num_envs=1, seed=0)
    ep = episode_arrays(env.rollout(1, PIDPolicy(env)))
    ep.heading[:] = math.pi / 2  # heading east: bow to +y (right), starboard to -x (down)
    ep.rudder[:] = math.radians(30.0)  # starboard rudder
    ax = Figure().add_subplot()
    hull, bar, *_ = draw_ship(ax, ep, 0, 0)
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


def test_what_is_drawn_follows_the_episode(episode):
    scenario, rollout, extras = episode
    ep = episode_arrays(rollout, scenario, **{k: extras[k] for k in extras if k != "control_dt"})
    ax = Figure().add_subplot()
    draw_background(ax, ep)
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    if scenario == "navigation":  # 3 landmarks (disc + dot), one target ring
        assert len(circles) == 3 * 2 + 1 and not ax.lines and not shows_domains(ep)
    else:  # 2 goals (disc + dot) and the meeting point P
        assert len(circles) == 2 * 2 and len(ax.lines) == 1 and shows_domains(ep)
        ep.goals = None
        assert not shows_domains(ep)
