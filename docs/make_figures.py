"""Make the rendering figures of docs/rendering.md: ``python docs/make_figures.py``.

One PID-baseline episode per scenario (seeds chosen to show a turn in navigation and a close
crossing without collision in collision), drawn with :mod:`marine_rl.viz` into
``docs/img/{navigation,collision}_episode.{png,gif}``.
"""

from __future__ import annotations

from pathlib import Path

from marine_rl.algos import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.viz import animate_episode, episode_from_env, plot_episode

IMG = Path(__file__).resolve().parent / "img"
EPISODES = {"navigation": (ShipNavigationEnv, 1), "collision": (ShipCollisionEnv, 7)}


def main() -> None:
    IMG.mkdir(exist_ok=True)
    for scenario, (env_cls, seed) in EPISODES.items():
        env = env_cls(num_envs=1, seed=seed)
        rollout, extras = episode_from_env(env, PIDPolicy(env))  # until done
        png, gif = IMG / f"{scenario}_episode.png", IMG / f"{scenario}_episode.gif"
        plot_episode(rollout, scenario, png, **extras)
        animate_episode(rollout, scenario, gif, **extras)
        print(f"{png} {png.stat().st_size // 1024} kB, {gif} {gif.stat().st_size // 1024} kB")


if __name__ == "__main__":
    main()
