"""Figures in the style of the paper's Figs. 3 and 4 (headless, matplotlib Agg)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from marine_rl.analysis.stats import bootstrap_ci


def save_figure(fig, path: Path) -> Path:
    """Lay out, write (making the folder) and close ``fig``; return ``path``."""
    path = Path(path)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def learning_curves(
    runs: list[dict],
    path: Path,
    title: str,
    paper: dict[str, float] | None = None,
    baseline: tuple[str, float] | None = None,
) -> Path:
    """Evaluation success vs frames: per run name the mean over seeds and the min–max band.

    ``runs``: entries of an experiment results file (``name``, ``seed``, ``curve`` =
    ``[[frames, success], ...]``). ``paper``: the paper's final success per name, drawn as dashed
    lines; ``baseline``: a labelled horizontal line (e.g. the PID).
    """
    by_name: dict[str, list[list[list[float]]]] = defaultdict(list)
    for r in runs:
        if r["curve"]:
            by_name[r["name"]].append(r["curve"])
    fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=120)
    many = len(by_name) > 10  # past the default cycle's 10 colours: tab20's dark, then light
    for i, (name, curves) in enumerate(sorted(by_name.items())):
        color = plt.get_cmap("tab20")((2 * i) % 20 + (2 * i) // 20 % 2) if many else f"C{i}"
        steps = min(len(c) for c in curves)
        frames = np.array([p[0] for p in curves[0][:steps]]) / 1e3
        values = np.array([[p[1] for p in c[:steps]] for c in curves]) * 100
        ax.plot(frames, values.mean(0), color=color, label=f"{name} ({len(curves)} seeds)")
        if len(curves) > 1:
            ax.fill_between(frames, values.min(0), values.max(0), color=color, alpha=0.2)
        if paper and name in paper:
            ax.axhline(paper[name] * 100, color=color, ls="--", lw=0.8)
    if baseline is not None:
        ax.axhline(baseline[1] * 100, color="k", ls=":", lw=1.0, label=baseline[0])
    ax.set_xlabel("frames [k]")
    ax.set_ylabel("evaluation success [%]")
    ax.set_ylim(-2, 102)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, path)


def rates_vs_level(
    panels: list[tuple[str, dict]],
    path: Path,
    title: str,
    ylabel: str = "success [%]",
) -> Path:
    """One panel per ``(x label, {level: per-seed rates})`` (or ``{series: {level: rates}}`` for
    several lines): the mean over seeds with its 95% bootstrap interval (error bars) and the
    seeds as dots, against the level."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.2), dpi=120)
    for ax, (xlabel, data) in zip(np.atleast_1d(axes), panels, strict=True):
        nested = data and isinstance(next(iter(data.values())), dict)
        for i, (label, by_level) in enumerate((data if nested else {None: data}).items()):
            levels = sorted(by_level)
            means = np.array([np.mean(by_level[v]) for v in levels]) * 100
            err = np.zeros((2, len(levels)))
            for j, v in enumerate(levels):
                if len(by_level[v]) > 1:
                    low, high = bootstrap_ci(np.array(by_level[v]))
                    err[:, j] = means[j] - 100 * low, 100 * high - means[j]
            ax.errorbar(levels, means, yerr=err, fmt="o-", capsize=3, color=f"C{i}", label=label)
            for v in levels:
                ax.plot([v] * len(by_level[v]), np.array(by_level[v]) * 100, "k.", ms=3, alpha=0.4)
        if nested:
            ax.legend(fontsize=7)
        ax.set(xlabel=xlabel, ylabel=ylabel, ylim=(-2, 102))
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def grouped_bars(
    groups: list[str],
    series: dict[str, list[list[float]]],
    path: Path,
    title: str,
    ylabel: str,
) -> Path:
    """Bars of the mean per group for each series (e.g. ours vs the paper's), with the per-seed
    values as dots; ``series[name][i]`` holds the values of ``groups[i]``."""
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(groups), 3.2), dpi=120)
    width = 0.8 / len(series)
    x = np.arange(len(groups))
    for i, (name, values) in enumerate(series.items()):
        pos = x + (i - (len(series) - 1) / 2) * width
        ax.bar(pos, [np.mean(v) for v in values], width, label=name, color=f"C{i}", alpha=0.8)
        for p, v in zip(pos, values, strict=True):
            if len(v) > 1:
                ax.plot([p] * len(v), v, "k.", ms=3, alpha=0.5)
    ax.set_xticks(x, groups)
    ax.set(ylabel=ylabel, title=title)
    ax.title.set_fontsize(10)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path)


def frames_to_level(
    series: dict[str, dict[int, list[tuple[float | None, float]]]],
    path: Path,
    title: str,
    xlabel: str = "ships N",
    ylabel: str = "frames to the level [k]",
) -> Path:
    """The learning cost against a size: per series and size the seeds' ``(frames at which the
    level was first reached or None, frames trained)``. Reached seeds are dots joined through
    their median (where more than half reached); seeds that never reached it are open triangles
    at their budget (a lower bound). Log scale."""
    fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=120)
    for i, (label, by_size) in enumerate(series.items()):
        sizes = sorted(by_size)
        medians = []
        for n in sizes:
            hit = [f / 1e3 for f, _ in by_size[n] if f is not None]
            miss = [b / 1e3 for f, b in by_size[n] if f is None]
            ax.plot([n] * len(hit), hit, ".", color=f"C{i}", ms=5, alpha=0.6)
            ax.plot([n] * len(miss), miss, "^", mfc="none", color=f"C{i}", ms=7)
            runs = sorted([*hit, *[np.inf] * len(miss)])
            medians.append(np.median(runs) if len(hit) > len(miss) else np.nan)
        ax.plot(sizes, medians, "s-", color=f"C{i}", ms=4, label=f"{label}, median")
    ax.plot([], [], "^", mfc="none", color="k", label="not reached (at its budget)")
    ax.set_xticks(sorted({n for by_size in series.values() for n in by_size}))
    ax.set(xlabel=xlabel, ylabel=ylabel, yscale="log")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return save_figure(fig, path)
