"""Drawing primitives of the ship top view on a matplotlib :class:`~matplotlib.axes.Axes`.

The picture is a chart: x (north) points up and y (east) to the right, in metres. Ships are drawn
as pointed hulls of their real size (L × B, 7 m × 1.27 m for ``usv7``) oriented by the heading ψ,
with a black bar at the stern at the actual rudder angle δ (trailing edge to starboard for δ > 0,
drawn 0.4 L long so the angle reads; not to scale) and an arrow of the velocity over the ground
(the distance the ship covers in ``arrow_seconds``). Landmarks are coloured circles (the goal
radius as a faint disc; the target of each ship ringed in its colour); goals are solid circles
in the ship's colour, with the meeting point P (the origin) as a cross; ship domains are dotted
circles of radius L/2, so two of them touch at the collision distance 2·S_r = L.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from marine_rl.viz.episode import Episode

SHIP_COLORS = ("tab:blue", "tab:orange", "tab:brown", "tab:gray", "navy", "olive")
LANDMARK_COLORS = ("tab:red", "tab:green", "tab:purple", "gold", "tab:cyan", "tab:pink", "lime")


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


def ship_color(i: int) -> str:
    """The colour of ship ``i``."""
    return SHIP_COLORS[i % len(SHIP_COLORS)]


def shows_domains(ep: Episode) -> bool:
    """Whether ship domains belong in the picture: an episode with goals and two or more ships
    (ships crossing to their goals, where the distance between them is what counts)."""
    return ep.goals is not None and ep.n_ships > 1


def draw_ship(
    ax: Axes,
    ep: Episode,
    frame: int,
    i: int,
    *,
    alpha: float = 1.0,
    arrow_seconds: float = 8.0,
    label_step: bool = False,
) -> list[Artist]:
    """Hull, rudder bar, velocity arrow ``arrow_seconds`` [s] long (and step label) of ship
    ``i`` at ``frame``."""
    pos, psi = ep.position[frame, i], float(ep.heading[frame, i])
    color = ship_color(i)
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


def _draw_landmarks(ax: Axes, ep: Episode) -> None:
    """Landmarks with their goal-radius discs, targets edged and ringed in the ship's colour."""
    targets = set() if ep.targets is None else {int(t) for t in ep.targets}
    for m, (x, y) in enumerate(ep.landmarks):
        color = LANDMARK_COLORS[m % len(LANDMARK_COLORS)]
        ax.add_patch(Circle((y, x), ep.goal_radius, facecolor=color, alpha=0.12, lw=0, zorder=1))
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
                    edgecolor=ship_color(i),
                    lw=1.2,
                    ls="--",
                    zorder=2,
                )
            )


def _draw_goals(ax: Axes, ep: Episode) -> None:
    """Goals in the ships' colours and the meeting point P at the origin."""
    for i, (x, y) in enumerate(ep.goals):
        color = ship_color(i)
        ax.add_patch(Circle((y, x), ep.goal_radius, facecolor=color, alpha=0.1, lw=0, zorder=1))
        ax.add_patch(Circle((y, x), 0.25 * ep.goal_radius, facecolor=color, lw=0, zorder=2))
    ax.plot([0.0], [0.0], marker="+", color="black", ms=10, mew=1.5, zorder=2)
    ax.annotate("P", (0.0, 0.0), xytext=(4, 4), textcoords="offset points", fontsize=9)


def draw_background(ax: Axes, ep: Episode) -> None:
    """What does not move: the landmarks and the goals the episode carries."""
    if ep.landmarks is not None:
        _draw_landmarks(ax, ep)
    if ep.goals is not None:
        _draw_goals(ax, ep)


def draw_domains(
    ax: Axes, ep: Episode, frame: int, ships: list[int], color: str = "black"
) -> list[Artist]:
    """Ship domains: dotted circles of radius L/2 around ``ships`` at ``frame``."""
    out = []
    for i in ships:
        x, y = ep.position[frame, i]
        circle = Circle((y, x), 0.5 * ep.L, fill=False, edgecolor=color, ls=":", lw=1.4, zorder=6)
        out.append(ax.add_patch(circle))
    return out


def view_limits(ep: Episode, margin: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Square (east, north) limits [m] around the tracks, 8 s arrows, landmarks and goals, with
    ``margin`` [m] (at least 1.3 goal radii around landmarks and goals)."""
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


def style_axes(ax: Axes, ep: Episode) -> None:
    """Chart axes: equal aspect, limits 2 L around what is drawn, labels, grid."""
    xlim, ylim = view_limits(ep, margin=2.0 * ep.L)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.grid(True, lw=0.4, alpha=0.5)


def new_figure(size: float, dpi: int, aspect: float = 1.0) -> Figure:
    """A headless figure ``size`` [in] high and ``aspect`` times as wide, on the Agg canvas."""
    fig = Figure(figsize=(size * aspect, size), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig
