"""X8 (paper Fig. 4f, g): rudder angles of the give-way and stand-on ships, cooperative vs not.

    python experiments/x8_rudder.py --coop runs/X6/maddpg_s{0..4} \
        --noncoop runs/X8/maddpg_noncoop_s{0..4} [--episodes 1000]

Each policy runs ``--episodes`` held-out evaluation episodes. In the episodes with a give-way
ship and a stand-on ship (crossing and overtaking), the rudder angle [deg] of the give-way and of
the stand-on ship is averaged per step over the live episodes, and per ship the path sailed is set
against the straight line from start to goal (the least travel any policy can reach). Steps
that fewer than 5% of those episodes (or 20) live to are left out. Writes
``experiments/results/X8_rudder.json`` and ``figures/X8_rudder.png``.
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

from marine_rl.analysis.plots import save_figure
from marine_rl.analysis.stats import welch_t_test
from marine_rl.experiment import evaluate_checkpoint

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def rudder_profile(policy: Path, episodes: int, seed: int) -> dict:
    """Mean rudder angle per step of the give-way and stand-on ships, and travel vs the bound."""
    _, _, per_episode, rollout = evaluate_checkpoint(policy, episodes, seed)
    info = rollout.get(("ships", "info"))
    done = rollout.get(("next", "done"))[..., 0]  # [B, T]
    live = (done.cumsum(-1) - done.long()) == 0
    give_way = info.get("give_way")[:, 0]  # [B, n] roles are fixed at the start
    has_role = give_way.any(-1)
    rudder = torch.rad2deg(info.get("rudder"))  # [B, T, n]
    gw = (rudder * give_way[:, None].float()).sum(-1)  # the give-way ship's rudder [B, T]
    so = (rudder * (~give_way)[:, None].float()).sum(-1)
    mask = live & has_role[:, None]
    count = mask.sum(0)
    steps = int((count >= max(20, 0.05 * int(has_role.sum()))).sum())  # steps with enough episodes
    mask, count = mask[:, :steps], count[:steps]
    gw, so = gw[:, :steps], so[:, :steps]
    start = info.get("position")[:, 0]
    straight = (info.get("goal")[:, 0] - start).norm(dim=-1)  # [B, n] m
    path = per_episode["path_length"]
    reached = per_episode["success"]
    return {
        "policy": str(policy),
        "episodes": episodes,
        "episodes_with_give_way": int(has_role.sum()),
        "steps_live": count.tolist(),
        "give_way_rudder_deg": ((gw * mask).sum(0) / count).tolist(),
        "stand_on_rudder_deg": ((so * mask).sum(0) / count).tolist(),
        "path_over_straight": float((path[reached] / straight[reached]).mean()),
        "straight_line_m": float(straight.mean()),
        "path_length_m": float(path.mean()),
        # per successful episode, both ships together: the paper's unit for its travel t-test
        "total_path_m": [round(float(x), 1) for x in path[reached].sum(-1)],
    }


def figure(result: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), dpi=110, sharey=True)
    for ax, mode in zip(axes, ("cooperative", "non_cooperative"), strict=True):
        for role, color in (("give_way", "C3"), ("stand_on", "C0")):
            curves = [r[f"{role}_rudder_deg"] for r in result[mode]]
            steps = min(len(c) for c in curves)
            values = np.array([c[:steps] for c in curves])
            label = f"{role.replace('_', '-')} ship"
            ax.plot(values.mean(0), color=color, label=label)
            ax.fill_between(range(steps), values.min(0), values.max(0), color=color, alpha=0.2)
        ax.axhline(0, color="k", lw=0.5)
        ax.set(title=mode.replace("_", "-"), xlabel="step")
    axes[0].set_ylabel("mean rudder angle [deg] (+ starboard)")
    axes[0].legend(fontsize=7)
    fig.suptitle("X8 (Fig. 4f, g): rudder angle vs step, crossing and overtaking", fontsize=10)
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coop", nargs="+", type=Path, required=True)
    parser.add_argument("--noncoop", nargs="+", type=Path, required=True)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=50_000, help="held-out evaluation seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    result = {}
    for mode, policies in (("cooperative", args.coop), ("non_cooperative", args.noncoop)):
        result[mode] = [rudder_profile(p, args.episodes, args.seed) for p in policies]
        ratio = np.mean([r["path_over_straight"] for r in result[mode]])
        print(f"{mode}: path / straight line {ratio:.3f} ({len(policies)} policies)")
    a, b = (np.concatenate([r["total_path_m"] for r in result[m]]) for m in result)
    result["travel_welch_over_episodes"] = welch_t_test(a, b)
    result["sign"] = "rudder > 0 turns to starboard"
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "X8_rudder.json").write_text(json.dumps(result, indent=1) + "\n")
    figure(result, RESULTS / "figures" / "X8_rudder.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
