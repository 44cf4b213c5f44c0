"""Headless matplotlib top views and animations of one ship episode (SPEC E3, paper Figs. 3c, 4e).

The picture is a chart: x (north) points up and y (east) to the right, in metres. Ships are drawn
as pointed hulls of their real size (L × B, 7 m × 1.27 m for ``usv7``) oriented by the heading ψ,
with a black bar at the stern at the actual rudder angle δ (trailing edge to starboard for δ > 0,
drawn 0.4 L long so the angle reads; not to scale) and an arrow of the velocity over the ground
(the distance the ship covers in ``arrow_seconds``). Navigation landmarks are coloured circles
(the goal radius as a faint disc; the target of each ship ringed in its colour); collision goals
are solid circles in the ship's colour, the meeting point P (the origin) a cross, and the ship
domains (dotted circles of radius L/2, so two of them touch at the collision distance 2·S_r = L)
are drawn at the moment of closest approach.

Input is a rollout TensorDict of one env with the time dim (``env.rollout(...)`` gives
``[num_envs, T]``: pick the env with ``env_index``; a ``[T]`` rollout is used as it is). Frames
are the states before the first step and after every step: ``rollout[0]`` then
``rollout["next"]``; a stack of states without ``"next"`` (what :class:`ShipParallelEnv` keeps) is
used frame by frame. Landmarks are not part of the rollout: pass ``landmarks=`` (``[M, 2]``), or
get them with :func:`env_extras` / :func:`episode_from_env`. Navigation targets are read from the
speaker's one-hot observation unless ``targets=`` is given; collision goals from
``("ships", "info", "goal")`` unless ``goals=`` is given.

Headless: figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas, never pyplot,
so no display is needed and the user's pyplot backend is left alone.

    rollout, extras = episode_from_env(env)            # one PID episode, num_envs=1 env
    plot_episode(rollout, "navigation", "episode.png", **extras)
    animate_episode(rollout, "navigation", "episode.gif", **extras)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from tensordict import TensorDictBase

from marine_rl.dynamics.params import ShipParams

SCENARIOS = ("navigation", "collision")
SHIP_COLORS = ("tab:blue", "tab:orange", "tab:brown", "tab:gray", "navy", "olive")
LANDMARK_COLORS = ("tab:red", "tab:green", "tab:purple", "gold", "tab:cyan", "tab:pink", "lime")
ENCOUNTER_NAMES = ("none", "head-on", "crossing", "overtaking")

# Ship observation layouts (see the env modules): u/U0 and v/U0 (ship frame), δ/δ_max.
_OBS_UV = {"navigation": (0, 1), "collision": (8, 9)}
_NAV_DELTA = 3
CRUISE_SPEED = 1.179  # m/s, the velocity scale of the observations (marine_rl.envs.base)


@dataclass
class Episode:
    """The per-frame arrays of one episode, in SI units (F = number of frames = steps + 1)."""

    scenario: str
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

    def closest_approach(self) -> tuple[int, int, int, float] | None:
        """(frame, ship i, ship j, distance [m]) of the closest pair over the frames."""
        if self.n_ships < 2:
            return None
        p = self.position
        d = np.linalg.norm(p[:, :, None] - p[:, None], axis=-1)
        d[:, np.arange(self.n_ships), np.arange(self.n_ships)] = np.inf
        f, i, j = np.unravel_index(np.argmin(d), d.shape)
        return int(f), int(i), int(j), float(d[f, i, j])


# ---- extracting an episode --------------------------------------------------------------------
def _check_scenario(scenario: str) -> None:
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario={scenario!r} is unknown: choose one of {list(SCENARIOS)}")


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
    scenario: str,
    *,
    env_index: int = 0,
    landmarks: Any = None,
    targets: Any = None,
    goals: Any = None,
    goal_radius: float = 10.0,
    params: ShipParams | str = "usv7",
) -> Episode:
    """Extract the arrays to draw from a rollout of one env (see the module docstring)."""
    _check_scenario(scenario)
    ship = _params(params)
    td = _one_env(rollout, env_index)
    if td.batch_size[0] < 1:
        raise ValueError("rollout is empty: it needs at least one frame")
    position = _frames(td, ("ships", "info", "position"))
    heading = _frames(td, ("ships", "info", "heading"))
    obs = _frames(td, ("ships", "observation"))
    if position is None or heading is None or obs is None:
        raise ValueError(
            "rollout lacks ('ships', 'info', 'position'/'heading') or ('ships', 'observation'):"
            " is it a rollout of ShipNavigationEnv/ShipCollisionEnv?"
        )
    rudder = _frames(td, ("ships", "info", "rudder"))
    if rudder is None:  # navigation: δ/δ_max is in the observation
        rudder = obs[..., _NAV_DELTA] * ship.delta_max
    iu, iv = _OBS_UV[scenario]
    u, v = obs[..., iu] * CRUISE_SPEED, obs[..., iv] * CRUISE_SPEED
    c, s = np.cos(heading), np.sin(heading)
    velocity = np.stack((u * c - v * s, u * s + v * c), axis=-1)

    n = position.shape[1]
    landmarks = _np(landmarks)
    targets = _np(targets)
    if scenario == "navigation" and targets is None:
        speaker = _frames(td, ("speaker", "observation"))
        if speaker is not None:
            targets = speaker[0, 0].reshape(n, -1).argmax(-1)
    goals = _np(goals)
    if scenario == "collision" and goals is None:
        goal_frames = _frames(td, ("ships", "info", "goal"))
        goals = None if goal_frames is None else goal_frames[0]
    reached = _frames(td, ("ships", "info", "reached"))
    collided = _frames(td, ("ships", "info", "collided"))
    min_sep = _frames(td, ("ships", "info", "min_separation"))
    return Episode(
        scenario=scenario,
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
    """What the rollout does not hold, read from the env after the episode: navigation
    ``landmarks`` [M, 2] and ``targets`` [n]; collision ``goals`` [n, 2]; ``goal_radius`` [m]
    and ``control_dt`` [s]. Keyword arguments of :func:`plot_episode` / :func:`animate_episode`."""
    base = getattr(env, "base_env", env)
    extras: dict[str, Any] = {
        "goal_radius": float(base.cfg.goal_radius),
        "control_dt": float(base.control_dt),
    }
    if hasattr(base, "landmarks"):
        extras["landmarks"] = base.landmarks[env_index].detach().cpu().numpy()
        extras["targets"] = base.target[env_index].detach().cpu().numpy()
    if hasattr(base, "goal"):
        extras["goals"] = base.goal[env_index].detach().cpu().numpy()
    return extras


def scenario_of(env: Any) -> str:
    """``"navigation"`` or ``"collision"`` for a ship env (or a TransformedEnv around one)."""
    from marine_rl.envs.collision import ShipCollisionEnv
    from marine_rl.envs.navigation import ShipNavigationEnv

    base = getattr(env, "base_env", env)
    if isinstance(base, ShipNavigationEnv):
        return "navigation"
    if isinstance(base, ShipCollisionEnv):
        return "collision"
    raise TypeError(f"{type(base).__name__} is not a ship env of marine_rl.envs")


def episode_from_env(
    env: Any, policy: Any = None, max_steps: int | None = None
) -> tuple[TensorDictBase, dict[str, Any]]:
    """Run one episode (until any env is done) and return ``(rollout, extras)``.

    ``policy`` defaults to the PID baseline; ``extras`` (:func:`env_extras` of env 0, plus
    ``params``) are keyword arguments of :func:`plot_episode` / :func:`animate_episode`.
    """
    base = getattr(env, "base_env", env)
    if policy is None:
        from marine_rl.algos.pid import PIDPolicy

        policy = PIDPolicy(base)
    steps = base.max_steps if max_steps is None else int(max_steps)
    with torch.no_grad():
        rollout = env.rollout(steps, policy, break_when_any_done=True)
    return rollout, {**env_extras(env), "params": base.params}


# ---- drawing ----------------------------------------------------------------------------------
def hull_outline(L: float, B: float, n_bow: int = 6) -> np.ndarray:
    """Pointed hull outline in the ship frame ``[P, 2]`` (forward, starboard) [m]: parallel
    sides from the transom to 0.2 L forward of midships, then a parabolic bow to the stem."""
    s = np.linspace(0.0, 1.0, n_bow)
    bow_x = 0.2 * L + 0.3 * L * s
    bow_y = 0.5 * B * (1.0 - s**2)
    starboard = np.stack((np.concatenate(([-0.5 * L], bow_x)), np.concatenate(([0.5 * B], bow_y))))
    port = starboard[:, -2::-1] * np.array([[1.0], [-1.0]])
    return np.concatenate((starboard, port), axis=1).T


def _to_earth(points: np.ndarray, position: np.ndarray, heading: float) -> np.ndarray:
    """Ship-frame points ``[P, 2]`` → plot coordinates ``[P, 2]`` = (east, north)."""
    c, s = math.cos(heading), math.sin(heading)
    north = position[0] + points[:, 0] * c - points[:, 1] * s
    east = position[1] + points[:, 0] * s + points[:, 1] * c
    return np.stack((east, north), axis=-1)


def _ship_color(i: int) -> str:
    return SHIP_COLORS[i % len(SHIP_COLORS)]


def _draw_ship(
    ax: Axes,
    ep: Episode,
    frame: int,
    i: int,
    *,
    alpha: float = 1.0,
    arrow_seconds: float = 8.0,
    label_step: bool = False,
) -> list[Artist]:
    """Hull, rudder bar, velocity arrow (and step label) of ship ``i`` at ``frame``."""
    pos, psi = ep.position[frame, i], float(ep.heading[frame, i])
    color = _ship_color(i)
    hull = _to_earth(hull_outline(ep.L, ep.B), pos, psi)
    artists: list[Artist] = [
        ax.add_patch(
            Polygon(
                hull, closed=True, facecolor=color, edgecolor="black", lw=0.6, alpha=alpha, zorder=4
            )
        )
    ]
    delta = float(ep.rudder[frame, i])
    bar = 0.4 * ep.L
    rudder = np.array(
        [[-0.5 * ep.L, 0.0], [-0.5 * ep.L - bar * math.cos(delta), bar * math.sin(delta)]]
    )
    r = _to_earth(rudder, pos, psi)
    artists += ax.plot(
        r[:, 0], r[:, 1], color="black", lw=2.0, alpha=alpha, solid_capstyle="butt", zorder=5
    )
    vel = ep.velocity[frame, i] * arrow_seconds
    if np.hypot(*vel) > 1e-6:  # from the stem, so the hull does not hide it
        stem = _to_earth(np.array([[0.5 * ep.L, 0.0]]), pos, psi)[0]
        arrow = ax.annotate(
            "",
            xy=(stem[0] + vel[1], stem[1] + vel[0]),
            xytext=(stem[0], stem[1]),
            arrowprops={
                "arrowstyle": "-|>",
                "color": color,
                "lw": 1.2,
                "alpha": alpha,
                "shrinkA": 0,
                "shrinkB": 0,
            },
            zorder=6,
        )
        artists.append(arrow)
    if label_step:  # the step number abeam to port
        at = _to_earth(np.array([[0.0, -(0.5 * ep.B + 0.3 * ep.L)]]), pos, psi)[0]
        label = ax.text(
            at[0],
            at[1],
            str(frame),
            fontsize=7,
            color="dimgray",
            ha="center",
            va="center",
            zorder=7,
        )
        artists.append(label)
    return artists


def _draw_background(ax: Axes, ep: Episode) -> None:
    if ep.landmarks is not None:
        targets = set() if ep.targets is None else {int(t) for t in ep.targets}
        for m, (x, y) in enumerate(ep.landmarks):
            color = LANDMARK_COLORS[m % len(LANDMARK_COLORS)]
            ax.add_patch(
                Circle((y, x), ep.goal_radius, facecolor=color, alpha=0.12, lw=0, zorder=1)
            )
            ax.add_patch(
                Circle(
                    (y, x),
                    0.25 * ep.goal_radius,
                    facecolor=color,
                    edgecolor="black" if m in targets else "none",
                    lw=1.5,
                    zorder=2,
                    label=f"landmark {m}" + (" (target)" if m in targets else ""),
                )
            )
        if ep.targets is not None:
            for i, t in enumerate(ep.targets):
                x, y = ep.landmarks[int(t)]
                ax.add_patch(
                    Circle(
                        (y, x),
                        ep.goal_radius * (1.0 + 0.08 * i),
                        fill=False,
                        edgecolor=_ship_color(i),
                        lw=1.2,
                        ls="--",
                        zorder=2,
                    )
                )
    if ep.goals is not None:
        for i, (x, y) in enumerate(ep.goals):
            color = _ship_color(i)
            ax.add_patch(Circle((y, x), ep.goal_radius, facecolor=color, alpha=0.1, lw=0, zorder=1))
            ax.add_patch(Circle((y, x), 0.25 * ep.goal_radius, facecolor=color, lw=0, zorder=2))
    if ep.scenario == "collision":
        ax.plot([0.0], [0.0], marker="+", color="black", ms=10, mew=1.5, zorder=2)
        ax.annotate("P", (0.0, 0.0), xytext=(4, 4), textcoords="offset points", fontsize=9)


def _draw_domains(
    ax: Axes, ep: Episode, frame: int, ships: list[int], color: str = "black"
) -> list[Artist]:
    """Ship domains: dotted circles of radius L/2 around ``ships`` at ``frame``."""
    out = []
    for i in ships:
        x, y = ep.position[frame, i]
        circle = Circle((y, x), 0.5 * ep.L, fill=False, edgecolor=color, ls=":", lw=1.4, zorder=6)
        out.append(ax.add_patch(circle))
    return out


def _limits(ep: Episode, margin: float) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = [ep.position.reshape(-1, 2), (ep.position + ep.velocity * 8.0).reshape(-1, 2)]
    pad = margin
    if ep.landmarks is not None:
        pts.append(ep.landmarks)
        pad = max(pad, ep.goal_radius * 1.3)
    if ep.goals is not None:
        pts.append(ep.goals)
        pad = max(pad, ep.goal_radius * 1.3)
    allp = np.concatenate(pts)
    lo, hi = allp.min(0) - pad, allp.max(0) + pad
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    return (centre[1] - half, centre[1] + half), (centre[0] - half, centre[0] + half)


def _outcome(ep: Episode, control_dt: float | None) -> str:
    steps = ep.n_frames - 1
    parts = [f"{steps} steps" + (f" ({steps * control_dt:.0f} s)" if control_dt else "")]
    if ep.reached is not None:
        parts.append(f"reached {int(ep.reached[-1].sum())}/{ep.n_ships}")
    if ep.collided is not None and ep.collided[-1]:
        parts.append("collision")
    if ep.min_separation is not None:
        parts.append(f"min sep {ep.min_separation[-1]:.1f} m")
    return ", ".join(parts)


def _encounter_name(ep: Episode) -> str | None:
    if ep.encounter is None or ep.n_ships < 2:
        return None
    codes = ep.encounter[:, 0, 1]
    labelled = codes[codes > 0]
    code = int(labelled[0]) if labelled.size else 0
    return ENCOUNTER_NAMES[code] if code < len(ENCOUNTER_NAMES) else str(code)


def _title(ep: Episode, control_dt: float | None) -> str:
    kind = _encounter_name(ep)
    return f"{ep.scenario}" + (f" ({kind})" if kind else "") + f": {_outcome(ep, control_dt)}"


def _style(ax: Axes, ep: Episode) -> None:
    xlim, ylim = _limits(ep, margin=2.0 * ep.L)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.grid(True, lw=0.4, alpha=0.5)


def _new_figure(size: float, dpi: int, aspect: float = 1.0) -> Figure:
    fig = Figure(figsize=(size * aspect, size), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _hull_frames(ep: Episode, every: int | None, spacing_L: float = 1.3) -> list[int]:
    """Frames that get a hull: every ``every`` steps, by default so that consecutive hulls of
    the median ship step lie about ``spacing_L`` ship lengths apart; the last frame always."""
    last = ep.n_frames - 1
    if last == 0:
        return [0]
    if every is None:
        step = np.median(np.linalg.norm(np.diff(ep.position, axis=0), axis=-1))
        every = math.ceil(spacing_L * ep.L / step) if step > 1e-6 else last
    every = max(1, int(every))
    frames = list(range(0, last + 1, every))
    if frames[-1] != last:
        if len(frames) > 1 and last - frames[-1] < every / 2:
            frames[-1] = last  # too close to the last one: replace it
        else:
            frames.append(last)
    return frames


def draw_episode(
    ax: Axes,
    ep: Episode,
    *,
    every: int | None = None,
    arrow_seconds: float = 8.0,
    control_dt: float | None = None,
    inset: bool = True,
    zoom: Axes | None = None,
) -> Axes:
    """Draw the whole episode ``ep`` on ``ax`` (the static top view). In collision the ship
    domains are drawn at the closest approach, with a zoom on it on ``zoom`` when given, else
    (``inset``) in an inset in the emptiest corner of ``ax``."""
    _draw_background(ax, ep)
    for i in range(ep.n_ships):
        track = ep.position[:, i]
        ax.plot(track[:, 1], track[:, 0], color=_ship_color(i), lw=1.2, zorder=3, label=f"ship_{i}")
        ax.plot(track[0, 1], track[0, 0], "o", mfc="white", mec=_ship_color(i), ms=5, zorder=3)
    frames = _hull_frames(ep, every)
    for f in frames:
        for i in range(ep.n_ships):
            _draw_ship(ax, ep, f, i, alpha=0.9, arrow_seconds=arrow_seconds, label_step=True)
    closest = ep.closest_approach() if ep.scenario == "collision" else None
    if closest is not None:
        f, i, j, _ = closest
        for k in (i, j):
            _draw_ship(ax, ep, f, k, arrow_seconds=arrow_seconds)
        _draw_domains(ax, ep, f, [i, j])
    _style(ax, ep)
    ax.set_title(_title(ep, control_dt), fontsize=10)
    corners = _free_corners(ax, ep)
    if closest is not None and zoom is not None:
        draw_closest_approach(zoom, ep, closest, arrow_seconds)
        ax.indicate_inset_zoom(zoom, edgecolor="gray", alpha=0.6)
    elif closest is not None and inset:
        _closest_inset(ax, ep, closest, corners.pop(0), arrow_seconds)
    ax.legend(loc=corners[0], fontsize=7, framealpha=0.8)
    return ax


_CORNERS = {
    "lower left": (0.0, 0.0),
    "lower right": (1.0, 0.0),
    "upper left": (0.0, 1.0),
    "upper right": (1.0, 1.0),
}


def _free_corners(ax: Axes, ep: Episode, size: float = 0.38) -> list[str]:
    """Legend locations ordered by how few drawn points lie in a ``size`` box at that corner."""
    pts = [ep.position.reshape(-1, 2)]
    for extra in (ep.landmarks, ep.goals):
        if extra is not None:
            pts.append(extra)
    pts = np.concatenate(pts)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fx, fy = (pts[:, 1] - x0) / (x1 - x0), (pts[:, 0] - y0) / (y1 - y0)
    margin = 0.1 * size  # points near the box count too (circles, hull extents)

    def crowd(corner: tuple[float, float]) -> float:
        cx, cy = corner
        inx = np.abs(fx - cx) < size + margin
        iny = np.abs(fy - cy) < size + margin
        return float((inx & iny).sum())

    return sorted(_CORNERS, key=lambda name: crowd(_CORNERS[name]))


def draw_closest_approach(
    zoom: Axes,
    ep: Episode,
    closest: tuple[int, int, int, float],
    arrow_seconds: float = 8.0,
    ticks: bool = True,
) -> Axes:
    """A zoom on the closest approach on ``zoom``: the two ships at that step (and faintly one
    step before), their ship domains and the distance between them."""
    f, i, j, d = closest
    for k in range(ep.n_ships):
        track = ep.position[:, k]
        zoom.plot(track[:, 1], track[:, 0], color=_ship_color(k), lw=1.0, zorder=3)
    for k in (i, j):
        if f > 0:
            _draw_ship(zoom, ep, f - 1, k, alpha=0.3, arrow_seconds=0.0)
        _draw_ship(zoom, ep, f, k, arrow_seconds=arrow_seconds / 4)
    _draw_domains(zoom, ep, f, [i, j])
    (xi, yi), (xj, yj) = ep.position[f, i], ep.position[f, j]
    zoom.plot([yi, yj], [xi, xj], color="black", lw=0.8, ls="--", zorder=6)
    half = max(1.5 * ep.L, 0.5 * d + ep.L)
    zoom.set_xlim((yi + yj) / 2 - half, (yi + yj) / 2 + half)
    zoom.set_ylim((xi + xj) / 2 - half, (xi + xj) / 2 + half)
    zoom.set_aspect("equal")
    zoom.set_facecolor("white")
    if ticks:
        zoom.tick_params(labelsize=7)
        zoom.set_xlabel("y (east) [m]", fontsize=8)
        zoom.grid(True, lw=0.4, alpha=0.5)
    else:
        zoom.set_xticks([])
        zoom.set_yticks([])
    zoom.set_title(
        f"closest approach: {d:.1f} m at step {f}\nship domains r = L/2 = {0.5 * ep.L:.1f} m",
        fontsize=8 if ticks else 7,
        pad=3,
    )
    return zoom


def _closest_inset(
    ax: Axes,
    ep: Episode,
    closest: tuple[int, int, int, float],
    corner: str,
    arrow_seconds: float,
    size: float = 0.34,
) -> Axes:
    """:func:`draw_closest_approach` in an inset at ``corner`` of ``ax``."""
    cx, cy = _CORNERS[corner]
    pad = 0.02
    x0 = pad if cx == 0 else 1 - size - pad
    y0 = pad if cy == 0 else 1 - size - pad - 0.06  # room for the inset's title
    inset = ax.inset_axes([x0, y0, size, size])
    draw_closest_approach(inset, ep, closest, arrow_seconds, ticks=False)
    ax.indicate_inset_zoom(inset, edgecolor="gray", alpha=0.6)
    return inset


def plot_episode(
    rollout: TensorDictBase,
    scenario: str,
    path: str | Path | None = None,
    ax: Axes | None = None,
    params: ShipParams | str = "usv7",
    *,
    env_index: int = 0,
    landmarks: Any = None,
    targets: Any = None,
    goals: Any = None,
    goal_radius: float = 10.0,
    control_dt: float | None = None,
    every: int | None = None,
    arrow_seconds: float = 8.0,
    inset: bool = True,
    size: float = 6.0,
    dpi: int = 120,
) -> Figure:
    """Top view of one episode: tracks, hulls every ``every`` steps (default: about 8 of them)
    with rudder bars and velocity arrows, landmarks/goals, ship domains at closest approach.

    Saves a PNG to ``path`` when given; draws on ``ax`` when given, else on a new figure.
    Returns the figure.
    """
    ep = episode_arrays(
        rollout,
        scenario,
        env_index=env_index,
        landmarks=landmarks,
        targets=targets,
        goals=goals,
        goal_radius=goal_radius,
        params=params,
    )
    zoom = None
    if ax is None:
        side = inset and scenario == "collision" and ep.n_ships > 1
        fig = _new_figure(size, dpi, aspect=1.5 if side else 1.0)
        if side:  # the zoom on the closest approach in a panel of its own
            grid = fig.add_gridspec(1, 2, width_ratios=(2.1, 1.0))
            ax, zoom = fig.add_subplot(grid[0]), fig.add_subplot(grid[1])
        else:
            ax = fig.add_subplot()
    else:
        fig = ax.figure
    draw_episode(
        ax,
        ep,
        every=every,
        arrow_seconds=arrow_seconds,
        control_dt=control_dt,
        inset=inset,
        zoom=zoom,
    )
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def render_rgb(rollout: TensorDictBase, scenario: str, **kwargs: Any) -> np.ndarray:
    """:func:`plot_episode` as an ``[H, W, 3]`` uint8 array (for ``render_mode="rgb_array"``)."""
    kwargs.setdefault("dpi", 80)
    fig = plot_episode(rollout, scenario, **kwargs)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def _draw_frame(ax: Axes, ep: Episode, frame: int, arrow_seconds: float) -> list[Artist]:
    """The moving part of an animation frame: tracks so far, ships, ship domains."""
    artists: list[Artist] = []
    for i in range(ep.n_ships):
        track = ep.position[: frame + 1, i]
        artists += ax.plot(track[:, 1], track[:, 0], color=_ship_color(i), lw=1.2, zorder=3)
        artists += _draw_ship(ax, ep, frame, i, arrow_seconds=arrow_seconds)
    if ep.scenario == "collision":
        p = ep.position[frame]
        d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(ep.n_ships) * 1e9
        for i in range(ep.n_ships):  # red while two domains overlap (closer than L)
            artists += _draw_domains(ax, ep, frame, [i], "red" if d[i].min() < ep.L else "black")
    return artists


def animate_episode(
    rollout: TensorDictBase,
    scenario: str,
    path: str | Path,
    params: ShipParams | str = "usv7",
    *,
    env_index: int = 0,
    landmarks: Any = None,
    targets: Any = None,
    goals: Any = None,
    goal_radius: float = 10.0,
    fps: float = 4.0,
    control_dt: float | None = None,
    arrow_seconds: float = 8.0,
    size: float = 5.0,
    dpi: int = 80,
) -> Path:
    """Animation of one episode, one frame per control step: GIF (Pillow) or, for a path ending
    in ``.mp4``, MP4 (needs ``ffmpeg`` on the PATH). Returns the path written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path={str(path)!r}: the animation is saved as .gif or .mp4")
    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise RuntimeError(
            "saving an .mp4 needs ffmpeg on the PATH (not found): install ffmpeg or save a .gif"
        )
    ep = episode_arrays(
        rollout,
        scenario,
        env_index=env_index,
        landmarks=landmarks,
        targets=targets,
        goals=goals,
        goal_radius=goal_radius,
        params=params,
    )
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot()
    _draw_background(ax, ep)
    _style(ax, ep)
    title = ax.set_title(" ", fontsize=10)
    fig.canvas.draw()  # lay the figure out once; frames then only swap the moving artists
    fig.set_layout_engine("none")
    moving: list[Artist] = []

    def update(frame: int) -> list[Artist]:
        for artist in moving:
            artist.remove()
        moving[:] = _draw_frame(ax, ep, frame, arrow_seconds)
        clock = f", t = {frame * control_dt:.0f} s" if control_dt else ""
        title.set_text(f"{ep.scenario}: step {frame}/{ep.n_frames - 1}{clock}")
        return [*moving, title]

    anim = animation.FuncAnimation(fig, update, frames=ep.n_frames, blit=False, repeat=False)
    if suffix == ".mp4":
        writer: animation.AbstractMovieWriter = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    anim.save(str(path), writer=writer, dpi=dpi)
    return path
