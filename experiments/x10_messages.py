"""X10 (paper Fig. 4h, k, l): what the trained collision ships say.

    python experiments/x10_messages.py [models/collision_maddpg ...] [--episodes 1000]

For each policy directory (a run or an exported model): 1000 held-out evaluation episodes, then
``marine_rl.analysis.messages.analyse``: message norm per step, the regression of the norm on the
distance to the meeting point before the meeting, the 31 × 31 grid of the mean norm around the
meeting point, and how often messages saturate (every element beyond ±0.9, norm near √3) after
it. Writes ``experiments/results/X10.json`` and ``experiments/results/figures/X10.png``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from marine_rl.analysis.messages import analyse, messages_from_rollout
from marine_rl.analysis.plots import save_figure
from marine_rl.experiment import evaluate_checkpoint

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def run(policy_dir: Path, episodes: int, seed: int) -> dict:
    _, summary, _, rollout = evaluate_checkpoint(policy_dir, episodes, seed)
    out = analyse(**messages_from_rollout(rollout))
    out["policy"] = str(policy_dir)
    out["eval_seed"] = seed
    out["success_rate"] = summary["success_rate"]
    return out


def figure(result: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.3), dpi=110)
    norms = np.array(result["norm_per_step"], dtype=float)
    axes[0].plot(np.arange(len(norms)), norms)
    axes[0].axhline(np.sqrt(3), color="k", ls=":", lw=0.8, label="√3")
    axes[0].set(xlabel="step", ylabel="mean message norm", title="(h) norm vs step")
    axes[0].legend(fontsize=7)
    reg = result["regression_before_meeting"]
    d = np.linspace(0, result["grid_extent_m"], 50)
    axes[1].plot(d, reg["intercept"] + reg["slope_per_m"] * d, color="r")
    axes[1].set(
        xlabel="distance to meeting point [m]",
        ylabel="norm before meeting",
        title=f"(k) slope {reg['slope_per_m']:.4f}/m, r = {reg['r']:.2f}",
    )
    ext = result["grid_extent_m"]
    grid = np.array(result["grid_mean_norm"], dtype=float)
    im = axes[2].imshow(grid.T, origin="lower", extent=(-ext, ext, -ext, ext), cmap="viridis")
    axes[2].set(xlabel="x − P_x [m]", ylabel="y − P_y [m]", title="(l) mean norm, 31 × 31")
    fig.colorbar(im, ax=axes[2], fraction=0.046)
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "policies", nargs="*", type=Path, default=[ROOT / "models/collision_maddpg"]
    )
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=20_000, help="held-out evaluation seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = [run(p, args.episodes, args.seed) for p in args.policies]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "X10.json").write_text(json.dumps({"runs": results}, indent=1) + "\n")
    figure(results[0], RESULTS / "figures" / "X10.png")
    for r in results:
        reg = r["regression_before_meeting"]
        before, after = r["norm_before_meeting_mean"], r["norm_after_meeting_mean"]
        print(
            f"{r['policy']}: slope {reg['slope_per_m']:.4f}/m (r {reg['r']:.3f}, "
            f"p {reg['p']:.2g}), norm before/after meeting {before:.3f}/{after:.3f}, "
            f"saturated after {r['saturated_after_meeting']:.1%}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
