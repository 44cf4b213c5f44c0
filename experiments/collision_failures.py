"""Where and when the collision scenario's failures happen (what limits the success goal).

    python experiments/collision_failures.py runs/X6/maddpg_s{0..4} [--episodes 2000]

Each policy runs ``--episodes`` held-out evaluation episodes. Per encounter type: the success and
collision rates, and of the collisions the share that happen in a step in which one or both ships
are already at their goals (``reached``), the collision point's distance from the meeting point
P, and the distance between the two ships' goals against the other episodes. Writes
``experiments/results/collision_failures.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from marine_rl.experiment import evaluate_checkpoint
from marine_rl.maritime.colregs import Encounter

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def failures(policy: Path, episodes: int, seed: int) -> dict:
    _, _, per_episode, rollout = evaluate_checkpoint(policy, episodes, seed)
    info = rollout.get(("next", "ships", "info"))
    rows = torch.arange(rollout.shape[0])
    step = info.get("collided")[..., 0].float().argmax(-1)  # first collision step [B]
    at_goal = info.get("reached")[rows, step].sum(-1)  # ships at their goals then [B]
    where = info.get("position")[rows, step].mean(1).norm(dim=-1)  # from P (the origin) [m]
    goal = rollout.get(("ships", "info", "goal"))[:, 0]
    goal_gap = (goal[:, 0] - goal[:, 1]).norm(dim=-1)
    out = {"policy": str(policy), "episodes": episodes}
    for kind in (Encounter.HEAD_ON, Encounter.CROSSING, Encounter.OVERTAKING):
        m = per_episode["encounter"] == int(kind)
        c = m & per_episode["collision"]
        n_c = int(c.sum())

        def share(mask: torch.Tensor, n_c: int = n_c) -> float | None:
            return float(mask.float().mean()) if n_c else None

        out[kind.name.lower()] = {
            "episodes": int(m.sum()),
            "success_rate": float(per_episode["success"][m].float().mean()),
            "collision_rate": float(c.sum() / m.sum().clamp(min=1)),
            "collisions_with_both_at_goal": share(at_goal[c] == 2),
            "collisions_with_one_at_goal": share(at_goal[c] == 1),
            "collision_distance_from_p_median_m": float(where[c].median()) if n_c else None,
            "goal_gap_m_collided": float(goal_gap[c].mean()) if n_c else None,
            "goal_gap_m_other": float(goal_gap[m & ~c].mean()),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=60_000, help="held-out evaluation seed")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    runs = [failures(p, args.episodes, args.seed) for p in args.policies]
    summary = {}
    for kind in ("head_on", "crossing", "overtaking"):
        keys = [k for k in runs[0][kind] if k != "episodes"]
        summary[kind] = {
            k: float(np.mean([r[kind][k] for r in runs if r[kind][k] is not None]))
            for k in keys
            if any(r[kind][k] is not None for r in runs)
        }
        print(kind, {k: round(v, 3) for k, v in summary[kind].items()})
    out = {"episodes": args.episodes, "summary_mean_over_policies": summary, "runs": runs}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "collision_failures.json").write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
