"""The arrays of one ship episode, extracted from a rollout (numpy; nothing is drawn here).

Input is a rollout TensorDict of a ship env with the time dim (``env.rollout(...)`` gives
``[num_envs, T]``: pick the env with ``env_index``; a ``[T]`` rollout is used as it is). The
episode ends at the first step whose ``("next", "done")`` is set: a rollout with
``break_when_any_done=False`` goes on with auto-reset episodes, and those are dropped. Frames
are the states before the first step and after every step: ``rollout[0]`` then
``rollout["next"]``; a stack of states without ``"next"`` (what :class:`ShipParallelEnv` keeps)
is used frame by frame, uncut.

Read per frame from ``("ships", "info")``: ``position`` [n, 2] m, ``heading`` [n] rad,
``velocity`` [n, 2] m/s, and when present ``rudder``, ``reached``, ``collided``, ``encounter``,
``min_separation``. Landmarks are not part of the rollout: pass ``landmarks=`` (``[M, 2]``), or
get them with :func:`env_extras` / :func:`episode_from_env`. Targets are read from the speaker's
one-hot observation unless ``targets=`` is given; goals from ``("ships", "info", "goal")`` unless
``goals=`` is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase

from marine_rl.dynamics.params import ShipParams


@dataclass
class Episode:
    """The per-frame arrays of one episode, in SI units (F = number of frames = steps + 1)."""

    label: str | None  # what the episode is, for titles (e.g. the scenario name)
    position: np.ndarray  # [F, n, 2] m, (x north, y east)
    heading: np.ndarray  # [F, n] rad, clockwise from north
    rudder: np.ndarray  # [F, n] rad, + to starboard
    velocity: np.ndarray  # [F, n, 2] m/s over the ground, (north, east)
    landmarks: np.ndarray | None  # [M, 2] m
    targets: np.ndarray | None  # [n] landmark index per ship
    goals: np.ndarray | None  # [n, 2] m
    reached: np.ndarray | None  # [F, n]
    collided: np.ndarray | None  # [F]
    encounter: np.ndarray | None  # [F, n, n]
    min_separation: np.ndarray | None  # [F] m (the env's, along the straight segments)
    goal_radius: float
    L: float
    B: float

    @property
    def n_frames(self) -> int:
        return self.position.shape[0]

    @property
    def n_ships(self) -> int:
        return self.position.shape[1]

    def separations(self) -> np.ndarray:
        """Distance between every pair of ships ``[F, n, n]`` m, ``inf`` on the diagonal."""
        p = self.position
        d = np.linalg.norm(p[:, :, None] - p[:, None], axis=-1)
        d[:, np.arange(self.n_ships), np.arange(self.n_ships)] = np.inf
        return d

    def closest_approach(self) -> tuple[int, int, int, float] | None:
        """(frame, ship i, ship j, distance [m]) of the closest pair over the frames."""
        if self.n_ships < 2:
            return None
        d = self.separations()
        f, i, j = np.unravel_index(np.argmin(d), d.shape)
        return int(f), int(i), int(j), float(d[f, i, j])


def _params(params: ShipParams | str) -> ShipParams:
    return params if isinstance(params, ShipParams) else ShipParams.load(params)


def _one_env(rollout: TensorDictBase, env_index: int) -> TensorDictBase:
    """The ``[T]`` rollout of one env."""
    if rollout.batch_dims == 1:
        return rollout
    if rollout.batch_dims != 2:
        raise ValueError(
            f"rollout has batch size {tuple(rollout.batch_size)}: expected [T] or [num_envs, T]"
        )
    names = rollout.names
    time_dim = names.index("time") if "time" in names else 1
    env_dim = 1 - time_dim
    if not -rollout.batch_size[env_dim] <= env_index < rollout.batch_size[env_dim]:
        raise ValueError(
            f"env_index={env_index} is out of range for {rollout.batch_size[env_dim]} envs"
        )
    return rollout.unbind(env_dim)[env_index]


def _first_episode(td: TensorDictBase) -> TensorDictBase:
    """The steps of a ``[T]`` rollout up to and including the first with ``("next", "done")``."""
    if ("next", "done") not in td.keys(True, True):
        return td
    done = td.get(("next", "done")).reshape(td.batch_size[0], -1).any(-1)
    if not done.any():
        return td
    return td[: int(done.nonzero()[0, 0]) + 1]


def _frames(rollout: TensorDictBase, key: tuple[str, ...]) -> np.ndarray | None:
    """``key`` at every frame: before the first step, then after each step."""
    if key not in rollout.keys(True, True):
        return None
    if ("next", *key) in rollout.keys(True, True):
        value = torch.cat((rollout.get(key)[:1], rollout.get(("next", *key))), dim=0)
    else:
        value = rollout.get(key)
    value = value.detach().cpu()
    if value.is_floating_point():
        value = value.to(torch.float64)
    return value.numpy()


def _np(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    return np.asarray(value)


def episode_arrays(
    rollout: TensorDictBase,
    scenario: str | None = None,
    *,
    env_index: int = 0,
    landmarks: Any = None,
    targets: Any = None,
    goals: Any = None,
    goal_radius: float = 10.0,
    params: ShipParams | str = "usv7",
) -> Episode:
    """The first episode of env ``env_index`` of ``rollout`` (see the module docstring).

    ``scenario`` only labels the episode (:attr:`Episode.label`, used in titles); ``landmarks``
    [M, 2] m, ``targets`` [n], ``goals`` [n, 2] m; ``goal_radius`` [m]; ``params`` the ship (or
    its name) for L, B [m] and δ_max.
    """
    ship = _params(params)
    td = _one_env(rollout, env_index)
    if td.batch_size[0] < 1:
        raise ValueError("rollout is empty: it needs at least one frame")
    td = _first_episode(td)
    position = _frames(td, ("ships", "info", "position"))
    heading = _frames(td, ("ships", "info", "heading"))
    velocity = _frames(td, ("ships", "info", "velocity"))
    rudder = _frames(td, ("ships", "info", "rudder"))
    if position is None or heading is None or velocity is None or rudder is None:
        raise ValueError(
            "rollout lacks ('ships', 'info', 'position'/'heading'/'velocity'/'rudder'): "
            "is it a rollout of a ship env?"
        )

    n = position.shape[1]
    landmarks = _np(landmarks)
    targets = _np(targets)
    if targets is None:
        speaker = _frames(td, ("speaker", "observation"))
        if speaker is not None:
            targets = speaker[0, 0].reshape(n, -1).argmax(-1)
    goals = _np(goals)
    if goals is None:
        goal_frames = _frames(td, ("ships", "info", "goal"))
        goals = None if goal_frames is None else goal_frames[0]
    reached = _frames(td, ("ships", "info", "reached"))
    collided = _frames(td, ("ships", "info", "collided"))
    min_sep = _frames(td, ("ships", "info", "min_separation"))
    return Episode(
        label=scenario,
        position=position,
        heading=heading,
        rudder=rudder,
        velocity=velocity,
        landmarks=None if landmarks is None else landmarks.reshape(-1, 2).astype(np.float64),
        targets=None if targets is None else targets.reshape(-1).astype(int),
        goals=None if goals is None else goals.reshape(n, 2).astype(np.float64),
        reached=reached,
        collided=None if collided is None else collided.any(-1),
        encounter=_frames(td, ("ships", "info", "encounter")),
        min_separation=None if min_sep is None else min_sep[:, 0],
        goal_radius=float(goal_radius),
        L=ship.L,
        B=ship.B,
    )


def env_extras(env: Any, env_index: int = 0) -> dict[str, Any]:
    """What the rollout does not hold, read from the env as it is now (so after a single
    episode): ``landmarks`` [M, 2] m and ``targets`` [n] when the env has landmarks, ``goals``
    [n, 2] m when it has goals, ``goal_radius`` [m] and ``control_dt`` [s]. Keyword arguments
    of :func:`~marine_rl.viz.plot_episode` / :func:`~marine_rl.viz.animate_episode`."""
    base = getattr(env, "base_env", env)
    extras: dict[str, Any] = {
        "goal_radius": float(base.cfg.goal_radius),
        "control_dt": float(base.control_dt),
    }
    landmarks = getattr(base, "landmarks", None)
    if landmarks is not None:
        extras["landmarks"] = landmarks[env_index].detach().cpu().numpy()
        extras["targets"] = base.target[env_index].detach().cpu().numpy()
    goal = getattr(base, "goal", None)
    if goal is not None:
        extras["goals"] = goal[env_index].detach().cpu().numpy()
    return extras


def episode_from_env(
    env: Any, policy: Any, max_steps: int | None = None
) -> tuple[TensorDictBase, dict[str, Any]]:
    """Run ``policy`` for one episode (until any env is done) and return ``(rollout, extras)``.

    ``policy``: e.g. ``marine_rl.algos.PIDPolicy(env.base_env)``; ``max_steps``: the env's by
    default; ``extras``
    (:func:`env_extras` of env 0, plus ``params``) are keyword arguments of
    :func:`~marine_rl.viz.plot_episode` / :func:`~marine_rl.viz.animate_episode`.
    """
    base = getattr(env, "base_env", env)
    steps = base.max_steps if max_steps is None else int(max_steps)
    with torch.no_grad():
        rollout = env.rollout(steps, policy, break_when_any_done=True)
    return rollout, {**env_extras(env), "params": base.params}
