"""Figures of one ship episode: the static top view (PNG or RGB array) and its animation.

Headless: figures are :class:`matplotlib.figure.Figure` objects on the Agg canvas, never pyplot,
so no display is needed and the user's pyplot backend is left alone. What is drawn follows from
what the episode carries (see :mod:`marine_rl.viz.draw`): landmarks and targets, goals, and ship
domains at the closest approach when there are goals and two or more ships.

    rollout, extras = episode_from_env(env)            # one PID episode, num_envs=1 env
    plot_episode(rollout, "navigation", "episode.png", **extras)
    animate_episode(rollout, "navigation", "episode.gif", **extras)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from tensordict import TensorDictBase

from marine_rl.dynamics.params import ShipParams
from marine_rl.viz.draw import (
    draw_background,
    draw_domains,
    draw_ship,
    new_figure,
    ship_color,
    shows_domains,
    style_axes,
)
from marine_rl.viz.episode import Episode, episode_arrays

ENCOUNTER_NAMES = ("none", "head-on", "crossing", "overtaking")

_CORNERS = {
    "lower left": (0.0, 0.0),
    "lower right": (1.0, 0.0),
    "upper left": (0.0, 1.0),
    "upper right": (1.0, 1.0),
}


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
    """``"<label> (<encounter>): <outcome>"``, or ``"<encounter>: <outcome>"`` without a label."""
    head, kind = ep.label, _encounter_name(ep)
    if kind:
        head = f"{head} ({kind})" if head else kind
    outcome = _outcome(ep, control_dt)
    return f"{head}: {outcome}" if head else outcome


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
    """A zoom on the closest approach ``(frame, i, j, distance [m])`` on ``zoom``: the two ships
    at that step (and faintly one step before), their ship domains and the distance between
    them."""
    f, i, j, d = closest
    for k in range(ep.n_ships):
        track = ep.position[:, k]
        zoom.plot(track[:, 1], track[:, 0], color=ship_color(k), lw=1.0, zorder=3)
    for k in (i, j):
        if f > 0:
            draw_ship(zoom, ep, f - 1, k, alpha=0.3, arrow_seconds=0.0)
        draw_ship(zoom, ep, f, k, arrow_seconds=arrow_seconds / 4)
    draw_domains(zoom, ep, f, [i, j])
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
    """Draw the whole episode ``ep`` on ``ax`` (the static top view). With goals and two or more
    ships the ship domains are drawn at the closest approach, with a zoom on it on ``zoom`` when
    given, else (``inset``) in an inset in the emptiest corner of ``ax``."""
    draw_background(ax, ep)
    for i in range(ep.n_ships):
        track = ep.position[:, i]
        ax.plot(track[:, 1], track[:, 0], color=ship_color(i), lw=1.2, zorder=3, label=f"ship_{i}")
        ax.plot(track[0, 1], track[0, 0], "o", mfc="white", mec=ship_color(i), ms=5, zorder=3)
    for f in _hull_frames(ep, every):
        for i in range(ep.n_ships):
            draw_ship(ax, ep, f, i, alpha=0.9, arrow_seconds=arrow_seconds, label_step=True)
    closest = ep.closest_approach() if shows_domains(ep) else None
    if closest is not None:
        f, i, j, _ = closest
        for k in (i, j):
            draw_ship(ax, ep, f, k, arrow_seconds=arrow_seconds)
        draw_domains(ax, ep, f, [i, j])
    style_axes(ax, ep)
    ax.set_title(_title(ep, control_dt), fontsize=10)
    corners = _free_corners(ax, ep)
    if closest is not None and zoom is not None:
        draw_closest_approach(zoom, ep, closest, arrow_seconds)
        ax.indicate_inset_zoom(zoom, edgecolor="gray", alpha=0.6)
    elif closest is not None and inset:
        _closest_inset(ax, ep, closest, corners.pop(0), arrow_seconds)
    ax.legend(loc=corners[0], fontsize=7, framealpha=0.8)
    return ax


def plot_episode(
    rollout: TensorDictBase,
    scenario: str | None = None,
    path: str | Path | None = None,
    ax: Axes | None = None,
    params: ShipParams | str = "usv7",
    *,
    control_dt: float | None = None,
    every: int | None = None,
    arrow_seconds: float = 8.0,
    inset: bool = True,
    size: float = 6.0,
    dpi: int = 120,
    **extract: Any,
) -> Figure:
    """Top view of the first episode of env ``env_index`` in ``rollout``: tracks, hulls every
    ``every`` steps (default: about 1.3 L of track apart) with rudder bars and velocity arrows
    ``arrow_seconds`` [s] long, landmarks/goals, ship domains at the closest approach.

    ``scenario`` only labels the title; ``params`` and ``extract`` (``env_index``, ``landmarks``,
    ``targets``, ``goals``, ``goal_radius``) go to :func:`~marine_rl.viz.episode_arrays`;
    ``control_dt`` [s] puts the duration in the title.
    Saves a PNG to ``path`` when given; draws on ``ax`` when given, else on a new figure
    ``size`` [in] high (with a side panel for the closest approach). Returns the figure.
    """
    ep = episode_arrays(rollout, scenario, params=params, **extract)
    zoom = None
    if ax is None:
        side = inset and shows_domains(ep)
        fig = new_figure(size, dpi, aspect=1.5 if side else 1.0)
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


def render_rgb(rollout: TensorDictBase, scenario: str | None = None, **kwargs: Any) -> np.ndarray:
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
        artists += ax.plot(track[:, 1], track[:, 0], color=ship_color(i), lw=1.2, zorder=3)
        artists += draw_ship(ax, ep, frame, i, arrow_seconds=arrow_seconds)
    if shows_domains(ep):
        d = ep.separations()[frame]
        for i in range(ep.n_ships):  # red while two domains overlap (closer than L)
            artists += draw_domains(ax, ep, frame, [i], "red" if d[i].min() < ep.L else "black")
    return artists


def animate_episode(
    rollout: TensorDictBase,
    scenario: str | None = None,
    path: str | Path | None = None,
    params: ShipParams | str = "usv7",
    *,
    fps: float = 4.0,
    control_dt: float | None = None,
    arrow_seconds: float = 8.0,
    size: float = 5.0,
    dpi: int = 80,
    **extract: Any,
) -> Path:
    """Animation of the first episode of env ``env_index`` in ``rollout``, one frame per control
    step at ``fps``: GIF (Pillow) or, for a ``path`` ending in ``.mp4``, MP4 (needs ``ffmpeg`` on
    the PATH). ``scenario`` only labels the title; the other arguments as in
    :func:`plot_episode`. Returns the path written."""
    if path is None:
        raise ValueError("path=None: give the .gif or .mp4 file to write")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"path={str(path)!r}: the animation is saved as .gif or .mp4")
    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise RuntimeError(
            "saving an .mp4 needs ffmpeg on the PATH (not found): install ffmpeg or save a .gif"
        )
    ep = episode_arrays(rollout, scenario, params=params, **extract)
    fig = new_figure(size, dpi)
    ax = fig.add_subplot()
    draw_background(ax, ep)
    style_axes(ax, ep)
    title = ax.set_title(" ", fontsize=10)
    fig.canvas.draw()  # lay the figure out once; frames then only swap the moving artists
    fig.set_layout_engine("none")
    moving: list[Artist] = []
    label = f"{ep.label}: " if ep.label else ""

    def update(frame: int) -> list[Artist]:
        for artist in moving:
            artist.remove()
        moving[:] = _draw_frame(ax, ep, frame, arrow_seconds)
        clock = f", t = {frame * control_dt:.0f} s" if control_dt else ""
        title.set_text(f"{label}step {frame}/{ep.n_frames - 1}{clock}")
        return [*moving, title]

    anim = animation.FuncAnimation(fig, update, frames=ep.n_frames, blit=False, repeat=False)
    if suffix == ".mp4":
        writer: animation.AbstractMovieWriter = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    anim.save(str(path), writer=writer, dpi=dpi)
    return path


def plot_cases(
    episodes: dict[str, tuple[TensorDictBase, int]],
    rows: list[dict[str, Any]],
    path: str | Path | None = None,
    params: ShipParams | str = "usv7",
    *,
    columns: int = 6,
    panel: float = 2.6,
    dpi: int = 110,
) -> Figure:
    """One panel per case of a scenario-file evaluation (:mod:`marine_rl.experiment.cases`):
    the tracks of the case's first episode, titled with the case, whether it passed and its
    closest approach. ``episodes``: case → (rollout, env index); ``rows``: the summary's
    ``cases`` (skipped cases get an empty panel). Saves a PNG to ``path`` when given."""
    count = len(rows)
    lines = math.ceil(count / columns)
    fig = new_figure(panel * lines, dpi, aspect=columns / lines)
    for k, row in enumerate(rows):
        ax = fig.add_subplot(lines, columns, k + 1)
        if row["case"] not in episodes:
            ax.set_axis_off()
            ax.set_title(f"{row['case']}: skipped", fontsize=8)
            continue
        rollout, env_index = episodes[row["case"]]
        ep = episode_arrays(rollout, params=params, env_index=env_index)
        draw_background(ax, ep)
        for i in range(ep.n_ships):
            track = ep.position[:, i]
            ax.plot(track[:, 1], track[:, 0], color=ship_color(i), lw=1.0)
            ax.plot(track[0, 1], track[0, 0], "o", mfc="white", mec=ship_color(i), ms=3)
        for i in range(ep.n_ships):
            draw_ship(ax, ep, len(track) - 1, i, alpha=0.9, arrow_seconds=0.0)
        style_axes(ax, ep)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("")
        ax.set_ylabel("")
        verdict = "passed" if row["passed"] else "failed"
        ax.set_title(
            f"{row['case']}: {verdict}, {row['closest_approach_L']:.1f} L",
            fontsize=8,
            color="black" if row["passed"] else "firebrick",
        )
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
