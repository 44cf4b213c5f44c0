"""Figures in the style of the paper's Figs. 3 and 4 (headless, matplotlib Agg)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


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
    for i, (name, curves) in enumerate(sorted(by_name.items())):
        color = f"C{i}"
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
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
