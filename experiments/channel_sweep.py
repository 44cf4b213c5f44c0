"""X3 / X4 (paper Fig. 3f, g): trained navigation policies tested across a channel's noise level.

    python experiments/channel_sweep.py X4 --channel awgn --field snr_db \
        --values 0,2.5,5,7.5,10,15,20 runs/X1/maddpg_s0 runs/X1/maddpg_s1 ...
    python experiments/channel_sweep.py X3 --channel bsc --field p_e \
        --values 0,0.1,0.2,0.3,0.4,0.5 runs/X2/maddpg_bsc_pe0.1_s0 ...

Each policy (a run or exported model directory) is evaluated on ``--episodes`` held-out episodes
per value with the channel replaced; "steps" is the episode length, so a failure counts as the
full 25 steps (as in the paper's figures). Writes ``experiments/results/<name>.json`` and
``figures/<name>.png``.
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
from marine_rl.experiment import evaluate_checkpoint
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import load_conf

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def sweep(policy: Path, channel: str, field: str, values, episodes: int, seed: int) -> list:
    ckpt = load_checkpoint(policy)
    out = []
    for value in values:
        config = {**ckpt["config"], "channel": {**load_conf("channel", channel), field: value}}
        _, summary, per_episode, _ = evaluate_checkpoint(policy, episodes, seed, config)
        out.append(
            {
                "value": value,
                "success_rate": summary["success_rate"],
                "steps_mean": float(per_episode["steps"].mean()),
            }
        )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", help="results name, e.g. X4")
    parser.add_argument("policies", nargs="+", type=Path)
    parser.add_argument("--channel", required=True, choices=["awgn", "bsc"])
    parser.add_argument("--field", required=True, help="snr_db (awgn) or p_e (bsc)")
    parser.add_argument("--values", required=True, help="comma-separated levels")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=40_000, help="held-out evaluation seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    values = [float(v) for v in args.values.split(",")]
    runs = []
    for policy in args.policies:
        trained = load_checkpoint(policy)["config"]["channel"]
        runs.append(
            {
                "policy": str(policy),
                "trained_channel": trained,
                "points": sweep(policy, args.channel, args.field, values, args.episodes, args.seed),
            }
        )
        print(policy, [(p["value"], round(p["steps_mean"], 2)) for p in runs[-1]["points"]])
    result = {"channel": args.channel, "field": args.field, "episodes": args.episodes, "runs": runs}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(result, indent=1) + "\n")
    figure(result, RESULTS / "figures" / f"{args.name}.png")
    return 0


def trained_label(channel: dict | None) -> str:
    """A short label of the channel a policy was trained on (None: the perfect channel)."""
    name = channel["name"] if channel else "perfect"
    if name == "bsc":
        return f"trained P_e = {channel['p_e']:g}"
    if name == "awgn":
        return f"trained σ² = {channel['sigma2']:g}"
    return f"trained {name}"


def figure(result: dict, path: Path) -> None:
    """Mean steps vs the test level, one line (mean and min–max band over seeds) per training
    channel, with the PID controller's mean steps to the true target (the paper's minimum)."""
    groups: dict[str, list] = {}
    for r in result["runs"]:
        groups.setdefault(trained_label(r["trained_channel"]), []).append(r["points"])
    fig, ax = plt.subplots(figsize=(5.5, 3.3), dpi=110)
    for label, runs in sorted(groups.items()):
        values = [p["value"] for p in runs[0]]
        steps = np.array([[p["steps_mean"] for p in points] for points in runs])
        ax.plot(values, steps.mean(0), "o-", ms=3, label=f"{label} ({len(runs)} seeds)")
        if len(runs) > 1:
            ax.fill_between(values, steps.min(0), steps.max(0), alpha=0.15)
    calibration = RESULTS / "calibration.json"
    if calibration.is_file():
        pid = json.loads(calibration.read_text())["navigation"]["pid_true_target"]
        ax.axhline(pid["mean_steps_to_goal"], color="r", ls=":", lw=1, label="PID minimum")
    ax.axhline(25, color="k", ls=":", lw=0.8, label="episode limit")
    ax.set(
        xlabel=f"test {result['channel']} {result['field']}", ylabel="mean steps (failures = 25)"
    )
    ax.legend(fontsize=6)
    save_figure(fig, path)


if __name__ == "__main__":
    raise SystemExit(main())
