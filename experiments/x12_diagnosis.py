"""X12 diagnosis: what the speaker says, where the listener goes, what one-hot moves allow.

    python experiments/x12_diagnosis.py runs/X12/maddpg_onehot_s0 ... [--episodes 1000]

Per policy (a run or model directory of mpe_speaker_listener or vmas_speaker_listener), on
held-out episodes of its deterministic policy:

- ``words_by_goal``: how often the speaker says each word (the argmax of its 3 values) per goal
  landmark, a 3 × 3 count over every step (a protocol: one word per goal);
- ``nearest_is_goal``: how often the landmark the listener ends nearest to is its goal;
- the final listener–goal distance (mean, quantiles), its mean per step, target reach.

Beside them, two oracle listeners that know the goal, in mpe2's physics (per step v ← 0.75 v +
0.5 u, p ← p + 0.1 v, so a no-op from (p, v) comes to rest at p + 0.3 v and a move u shifts that
rest point by 0.2 u): each step they pick the u whose rest point lies nearest the goal, from the
one-hot moves (u = 0 or a unit axis vector, what a listener with one-hot actions can do) or from
u ∈ [-1, 1]² (mpe2's continuous interface, a soft one-hot's u). Their target reach and final
distance are the ceilings of the two action forms under the same reach definition.

Writes ``experiments/results/X12_diagnosis.json``: the policies diagnosed now replace their
earlier entries, the others are kept.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from results_data import parse_policy_args, write_policy_rows

from marine_rl.envs.libs.mpe import mpe_distance
from marine_rl.experiment import evaluate_checkpoint

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)
#: the listener's moves in mpe2's order [no-op, −x, +x, −y, +y] as force directions u
MOVES = np.array([[0, 0], [-1, 0], [1, 0], [0, -1], [0, 1]], dtype=float)


def diagnose(policy_dir: Path, episodes: int, seed: int) -> dict:
    """The speaker's words per goal, the listener's final distances and landmarks."""
    _, summary, _, rollout = evaluate_checkpoint(policy_dir, episodes, seed)
    goal = rollout.get(("speaker", "observation"))[:, 0, 0].argmax(-1)  # colour → landmark
    words = rollout.get(("speaker", "action"))[..., 0, :].argmax(-1)  # [E, T]
    by_goal = torch.stack(
        [torch.bincount(words[goal == g].flatten(), minlength=3) for g in range(3)]
    )
    final = rollout.get(("next", "listener", "observation"))[:, -1, 0]
    landmarks = final[:, 2:8].unflatten(-1, (3, 2))  # relative to the listener
    distance = mpe_distance(rollout)  # [E, T]
    return {
        "policy": str(policy_dir),
        "eval_seed": seed,
        "success_rate": summary["success_rate"],
        "final_distance_mean": summary["final_distance_mean"],
        "final_distance_quantiles": dict(
            zip(
                map(str, QUANTILES),
                distance[:, -1].quantile(torch.tensor(QUANTILES)).tolist(),
                strict=True,
            )
        ),
        "distance_per_step": distance.mean(0).tolist(),
        "words_by_goal": by_goal.tolist(),
        "nearest_is_goal": float((landmarks.norm(dim=-1).argmin(-1) == goal).float().mean()),
        "return_mean": summary["return_mean"],
    }


def oracle(one_hot: bool, episodes: int, seed: int, steps: int = 25) -> dict:
    """Target reach and final distance of a goal-knowing listener (module docstring)."""
    rng = np.random.default_rng(seed)
    p, goal = rng.uniform(-1, 1, (2, episodes, 2))  # mpe2: uniform in [-1, 1]²
    v = np.zeros_like(p)
    ret = np.zeros(episodes)
    for _ in range(steps):
        if one_hot:
            rest = p[:, None] + 0.3 * v[:, None] + 0.2 * MOVES[None]
            u = MOVES[np.linalg.norm(rest - goal[:, None], axis=-1).argmin(1)]
        else:
            u = np.clip((goal - p - 0.3 * v) / 0.2, -1.0, 1.0)
        v = 0.75 * v + 0.5 * u
        p = p + 0.1 * v
        ret -= ((p - goal) ** 2).sum(-1)
    d = np.linalg.norm(p - goal, axis=-1)
    return {
        "episodes": episodes,
        "success_rate": float(np.mean(d < 0.115)),
        "final_distance_mean": float(d.mean()),
        "return_mean": float(ret.mean()),
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_policy_args(__doc__.splitlines()[0], argv)
    torch.set_num_threads(1)
    fresh = [diagnose(p, args.episodes, args.seed) for p in args.policies]
    oracles = {
        "oracle_one_hot": oracle(True, 100_000, args.seed),
        "oracle_fractional": oracle(False, 100_000, args.seed),
    }
    write_policy_rows("X12_diagnosis", fresh, **oracles)
    for r in fresh:
        print(
            f"{r['policy']}: reach {r['success_rate']:.1%}, final distance "
            f"{r['final_distance_mean']:.3f}, nearest landmark is the goal "
            f"{r['nearest_is_goal']:.1%}, words by goal {r['words_by_goal']}"
        )
    for kind in ("one_hot", "fractional"):
        o = oracles[f"oracle_{kind}"]
        print(
            f"oracle, {kind} moves: reach {o['success_rate']:.1%}, final distance "
            f"{o['final_distance_mean']:.3f}, return {o['return_mean']:.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
