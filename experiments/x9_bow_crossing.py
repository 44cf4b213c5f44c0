"""X9 (paper §5.3): above which |R_a − R_b| do the ships cross without manoeuvring?

    python experiments/x9_bow_crossing.py [models/collision_maddpg] [--episodes 4000]

R_a, R_b are the ships' initial distances from the meeting point P of their straight courses (the
origin of the collision env). An episode counts as a crossing "without manoeuvring" when neither
ship's heading departs from its initial course by more than ``--max-turn`` degrees before their
closest approach. Head-on and crossing encounters only (equal speeds, as in the paper). The
threshold is where a logistic fit of that event on |R_a − R_b| crosses 1/2, with a 95% bootstrap
interval over episodes; the paper reports 23.7 m. Writes ``experiments/results/X9.json`` and
``figures/X9.png``.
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

from marine_rl.analysis.stats import logistic_threshold
from marine_rl.experiment import evaluate_checkpoint
from marine_rl.maritime.colregs import Encounter

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def episodes(policy_dir: Path, n: int, seed: int) -> dict[str, np.ndarray]:
    """Per head-on/crossing episode: |R_a − R_b| [m], largest course change before the closest
    approach [deg], success."""
    _, _, per_episode, rollout = evaluate_checkpoint(policy_dir, n, seed)
    info = rollout.get(("ships", "info"))
    pos, heading = info.get("position").numpy(), info.get("heading").numpy()  # [E, T, 2, (2)]
    done = rollout.get(("next", "done"))[..., 0].numpy()
    valid = (np.cumsum(done, 1) - done) == 0
    radius = np.linalg.norm(pos[:, 0], axis=-1)  # [E, 2], P at the origin
    sep = np.where(valid, np.linalg.norm(pos[:, :, 0] - pos[:, :, 1], axis=-1), np.inf)
    t_meet = sep.argmin(1)
    turn = np.abs(np.angle(np.exp(1j * (heading - heading[:, :1]))))  # [E, T, 2]
    before = np.arange(turn.shape[1])[None, :, None] <= t_meet[:, None, None]
    max_turn = np.degrees(np.where(before & valid[..., None], turn, 0.0).max(axis=(1, 2)))
    kind = info.get("encounter")[:, 0, 0, 1].numpy()
    keep = np.isin(kind, [int(Encounter.HEAD_ON), int(Encounter.CROSSING)])
    return {
        "dr": np.abs(radius[:, 0] - radius[:, 1])[keep],
        "max_turn_deg": max_turn[keep],
        "success": per_episode["success"].numpy()[keep],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", nargs="?", type=Path, default=ROOT / "models/collision_maddpg")
    parser.add_argument("--episodes", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=30_000, help="held-out evaluation seed")
    parser.add_argument("--max-turn", type=float, default=10.0, help="degrees")
    parser.add_argument("--resamples", type=int, default=1000)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    ep = episodes(args.policy, args.episodes, args.seed)
    straight = ep["max_turn_deg"] <= args.max_turn
    fit, low, high = None, float("nan"), float("nan")
    if min(straight.sum(), (~straight).sum()) >= 10:  # a threshold needs both outcomes
        fit = logistic_threshold(ep["dr"], straight)
        rng = np.random.default_rng(0)
        boot = []
        for _ in range(args.resamples):
            i = rng.integers(0, ep["dr"].size, ep["dr"].size)
            boot.append(logistic_threshold(ep["dr"][i], straight[i])["threshold"])
        low, high = np.quantile(boot, [0.025, 0.975])
    edges = np.arange(0.0, ep["dr"].max() + 5.0, 5.0)
    idx = np.digitize(ep["dr"], edges) - 1
    bins = [
        {
            "dr_low": float(edges[k]),
            "episodes": int((idx == k).sum()),
            "straight": float(straight[idx == k].mean()),
            "max_turn_deg_median": float(np.median(ep["max_turn_deg"][idx == k])),
            "max_turn_deg_p10": float(np.percentile(ep["max_turn_deg"][idx == k], 10)),
        }
        for k in range(len(edges) - 1)
        if (idx == k).any()
    ]
    result = {
        "policy": str(args.policy),
        "episodes": int(ep["dr"].size),
        "max_turn_deg": args.max_turn,
        "threshold_m": None if fit is None else fit["threshold"],
        "threshold_ci95_m": None if fit is None else [float(low), float(high)],
        "logistic": fit,
        "straight_rate": float(straight.mean()),
        "success_rate": float(ep["success"].mean()),
        "bins": bins,
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "X9.json").write_text(json.dumps(result, indent=1) + "\n")
    fig, ax = plt.subplots(figsize=(5.5, 3.3), dpi=110)
    centres = [b["dr_low"] + 2.5 for b in bins]
    ax.plot(centres, [b["max_turn_deg_median"] for b in bins], "o-", label="median")
    ax.plot(centres, [b["max_turn_deg_p10"] for b in bins], "s--", label="10th percentile")
    ax.axhline(args.max_turn, color="C2", ls=":", label=f"'no manoeuvre' bound {args.max_turn:g}°")
    ax.axvline(23.7, color="k", ls=":", label="paper's threshold 23.7 m")
    ax.set(xlabel="|R_a − R_b| [m]", ylabel="largest course change before CPA [deg]")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    fig.tight_layout()
    (RESULTS / "figures").mkdir(parents=True, exist_ok=True)
    fig.savefig(RESULTS / "figures" / "X9.png")
    where = (
        "none (too few straight crossings)"
        if fit is None
        else (f"{fit['threshold']:.1f} m [{low:.1f}, {high:.1f}]")
    )
    print(
        f"threshold {where} over {ep['dr'].size} head-on/crossing episodes; "
        f"straight in {straight.mean():.1%}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
