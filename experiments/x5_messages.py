"""X5 (paper Fig. 3h): what values the navigation speaker sends, per training noise level.

    python experiments/x5_messages.py runs/X5 [--episodes 1000]

Every run under the directory (``<name>_s<seed>``, one name per training channel, e.g.
``maddpg_perfect`` or ``maddpg_awgn_sig0.3``) is evaluated deterministically on held-out
episodes; the speaker's message elements (its actions, before the channel) of every step before
the episode ends are pooled per name into a 40-bin histogram on [-1, 1], and per seed we keep the
share of elements at the boundary (abs value > 0.9) and the mean abs value. Writes
``experiments/results/X5_messages.json`` and ``figures/X5.png`` (the runs themselves are
collected in ``X5.json`` by ``experiments/seeds.py``).
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from marine_rl.analysis.plots import save_figure
from marine_rl.analysis.stats import bootstrap_ci
from marine_rl.experiment import evaluate_checkpoint

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
BINS = np.linspace(-1.0, 1.0, 41)
BOUNDARY = 0.9


def speaker_messages(run_dir: Path, episodes: int, seed: int) -> tuple[np.ndarray, float]:
    """The speaker's message elements of every live step, and the success rate."""
    _, summary, _, rollout = evaluate_checkpoint(run_dir, episodes, seed)
    done = rollout.get(("next", "done"))[..., 0]  # [B, T]
    live = (done.cumsum(-1) - done.long()) == 0  # steps up to and including the first done
    message = rollout.get(("speaker", "action"))[:, :, 0]  # [B, T, k]
    return message[live].flatten().numpy(), summary["success_rate"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="directory of <name>_s<seed> runs")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=30_000, help="held-out evaluation seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    groups: dict[str, list[Path]] = defaultdict(list)
    for run_dir in sorted(args.runs.glob("*_s*")):
        match = re.fullmatch(r"(.+)_s(\d+)", run_dir.name)
        if match and (run_dir / "eval.json").is_file():
            groups[match.group(1)].append(run_dir)
    if not groups:
        print(f"error: no finished runs (<name>_s<seed> with eval.json) under {args.runs}")
        return 1

    out = {"episodes": args.episodes, "bins": BINS.tolist(), "boundary": BOUNDARY, "levels": []}
    for name, dirs in sorted(groups.items()):
        counts = np.zeros(len(BINS) - 1)
        seeds = []
        for run_dir in dirs:
            values, success = speaker_messages(run_dir, args.episodes, args.seed)
            counts += np.histogram(values, BINS)[0]
            seeds.append(
                {
                    "run": run_dir.name,
                    "success_rate": success,
                    "boundary_share": float((np.abs(values) > BOUNDARY).mean()),
                    "abs_mean": float(np.abs(values).mean()),
                }
            )
        share = np.array([s["boundary_share"] for s in seeds])
        out["levels"].append(
            {
                "name": name,
                "seeds": seeds,
                "density": (counts / counts.sum() / np.diff(BINS)).tolist(),
                "boundary_share_mean": float(share.mean()),
                "boundary_share_ci95": list(bootstrap_ci(share)) if len(share) > 1 else None,
            }
        )
        print(f"{name}: {len(dirs)} seeds, boundary share {share.mean():.3f}")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "X5_messages.json").write_text(json.dumps(out, indent=1) + "\n")
    figure(out, RESULTS / "figures" / "X5.png")
    return 0


def figure(result: dict, path: Path) -> None:
    levels = result["levels"]
    fig, axes = plt.subplots(1, len(levels), figsize=(3 * len(levels), 2.8), dpi=110, sharey=True)
    bins = np.array(result["bins"])
    for ax, level in zip(np.atleast_1d(axes), levels, strict=True):
        ax.stairs(level["density"], bins, fill=True, alpha=0.7)
        ax.set(
            title=f"{level['name']} ({len(level['seeds'])} seeds)\n"
            f"abs > {result['boundary']}: {100 * level['boundary_share_mean']:.0f}%",
            xlabel="speaker message value",
        )
    np.atleast_1d(axes)[0].set_ylabel("density")
    save_figure(fig, path)


if __name__ == "__main__":
    raise SystemExit(main())
