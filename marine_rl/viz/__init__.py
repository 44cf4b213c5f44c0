"""Headless matplotlib top views and animations of ship episodes.

- :mod:`marine_rl.viz.episode`: the arrays of one episode, cut at its first done, from a
  rollout (:func:`episode_arrays`) and what the env holds besides (:func:`env_extras`).
- :mod:`marine_rl.viz.draw`: drawing primitives (hulls, rudder bars, velocity arrows,
  landmarks, goals, ship domains, chart axes).
- :mod:`marine_rl.viz.figures`: the top view (:func:`plot_episode`, :func:`render_rgb`) and
  the animation (:func:`animate_episode`).
"""

from marine_rl.viz.draw import LANDMARK_COLORS, SHIP_COLORS, hull_outline
from marine_rl.viz.episode import Episode, env_extras, episode_arrays, episode_from_env
from marine_rl.viz.figures import (
    ENCOUNTER_NAMES,
    animate_episode,
    draw_closest_approach,
    draw_episode,
    plot_cases,
    plot_episode,
    render_rgb,
)

__all__ = [
    "ENCOUNTER_NAMES",
    "LANDMARK_COLORS",
    "SHIP_COLORS",
    "Episode",
    "animate_episode",
    "draw_closest_approach",
    "draw_episode",
    "env_extras",
    "episode_arrays",
    "episode_from_env",
    "hull_outline",
    "plot_cases",
    "plot_episode",
    "render_rgb",
]
