"""Evaluation on a scenario file, case by case (``python -m marine_rl.evaluate <model>
scenario.file=<name|yaml>``).

Each case runs ``episodes_per_case`` episodes (one per env; the file's heading jitter makes them
differ). An episode passes when every learned ship reached its goal, no pair with a learned
ship came inside the safe passing distance (``scenario.safe_distance`` ship lengths) and every
learned ship that had to give way turned to starboard as COLREGs require; a case passes when
all its episodes pass. A fixed-N policy plays only the cases of the fleet size it was trained
for (the others are listed as skipped); a fleet policy (``algo.fleet``) plays every case.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase

from marine_rl.experiment.evaluation import evaluate_policy
from marine_rl.experiment.policy import policy_from_checkpoint
from marine_rl.maritime.safety import attach_safety_filter
from marine_rl.maritime.scenario_file import load_scenario_file


def _passed(ep: dict[str, torch.Tensor]) -> torch.Tensor:
    """Which episodes pass (module docstring): ``[E]``."""
    compliant = (ep["give_way_compliant"] | ~ep["give_way_obligated"]).all(-1)
    return ep["success"] & ~ep["inside_safe_distance"] & compliant


def _case_row(name: str, n: int, per_episode: dict[str, torch.Tensor], index: torch.Tensor):
    """The table row of one case from the episodes ``index`` of ``per_episode``."""
    ep = {key: value[index] for key, value in per_episode.items()}
    passed = _passed(ep)
    learned = ep["learned"]
    path = (ep["path_length"] * learned).sum(-1)
    straight = (ep["straight_distance"] * learned).sum(-1)
    overhead = path / straight - 1.0
    return {
        "case": name,
        "n_ships": n,
        "episodes": int(index.numel()),
        "passed": bool(passed.all()),
        "pass_rate": float(passed.float().mean()),
        "success_rate": float(ep["success"].float().mean()),
        "collision_rate": float(ep["collision"].float().mean()),
        "closest_approach_L": float(ep["closest_approach_L"].min()),
        # over the episodes in which every learned ship arrived (None: none did)
        "path_overhead": float(overhead[ep["success"]].mean())
        if bool(ep["success"].any())
        else None,
        "give_way_compliant": bool((ep["give_way_compliant"] == ep["give_way_obligated"]).all()),
    }


def evaluate_cases(
    ckpt: dict[str, Any],
    config: dict[str, Any],
    episodes_per_case: int,
    seed: int,
    safety: tuple[float, float] | None = None,
) -> tuple[dict[str, Any], dict[str, tuple[TensorDictBase, int]]]:
    """Score a checkpoint's policy on every case of ``config["scenario"]["file"]``; ``safety``
    (trigger distance [L], horizon [s]): behind a :mod:`~marine_rl.maritime.safety` filter.

    Returns (the summary: ``cases`` rows, ``cases_passed``, ``cases_evaluated``, rates over all
    evaluated episodes, with ``safety`` the share of ship-steps it steered, ``override_share``;
    the rollout and env index of each case's first episode, for figures).
    """
    scenario = config["scenario"]
    cases = load_scenario_file(scenario["file"]).cases
    trained_n = ckpt["config"]["scenario"]["n_ships"]
    any_n = bool(ckpt["config"]["algo"].get("fleet", False))  # fleet networks take any N
    rows: dict[str, dict] = {}
    episodes: dict[str, tuple[TensorDictBase, int]] = {}
    all_success, all_collision = [], []
    overrides = ship_steps = 0
    for n in sorted({len(c.ships) for c in cases}):
        if n != trained_n and not any_n:
            for case in (c for c in cases if len(c.ships) == n):
                rows[case.name] = {
                    "case": case.name,
                    "n_ships": n,
                    "skipped": (f"the policy was trained for {trained_n} ships (fixed-N)"),
                }
            continue
        sized = {**scenario, "n_ships": n, "file_fraction": 1.0, "fleet_sizes": None}
        sized = {**config, "scenario": sized}
        names = [c.name for c in cases if len(c.ships) == n]
        policy, env, _ = policy_from_checkpoint(ckpt, len(names) * episodes_per_case, seed, sized)
        if safety is not None:
            steering = attach_safety_filter(env, *safety)
        _, per_episode, rollout = evaluate_policy(env, policy, seed)
        if safety is not None:
            overrides, ship_steps = overrides + steering.overrides, ship_steps + steering.ship_steps
        for c, name in enumerate(names):
            index = (per_episode["case"] == c).nonzero().squeeze(-1)
            rows[name] = _case_row(name, n, per_episode, index)
            episodes[name] = (rollout, int(index[0]))
        all_success.append(per_episode["success"])
        all_collision.append(per_episode["collision"])
    table = [rows[c.name] for c in cases]
    evaluated = [r for r in table if "skipped" not in r]
    success = torch.cat(all_success) if all_success else torch.zeros(0, dtype=torch.bool)
    collision = torch.cat(all_collision) if all_collision else torch.zeros(0, dtype=torch.bool)
    summary = {
        "scenario_file": scenario["file"],
        "file_targets": scenario.get("file_targets", "file"),
        "episodes_per_case": episodes_per_case,
        "cases": table,
        "cases_passed": sum(r["passed"] for r in evaluated),
        "cases_evaluated": len(evaluated),
        "cases_total": len(table),
        "success_rate": float(success.float().mean()) if success.numel() else None,
        "collision_rate": float(collision.float().mean()) if collision.numel() else None,
    }
    if safety is not None:
        summary["override_share"] = overrides / ship_steps if ship_steps else 0.0
    return summary, episodes


def cases_table(summary: dict[str, Any]) -> str:
    """The per-case table of :func:`evaluate_cases`' summary as text (one line per case)."""
    lines = [
        f"{'case':>6} {'ships':>5} {'passed':>6} {'pass %':>6} {'coll %':>6} "
        f"{'closest L':>9} {'path +%':>7}"
    ]
    for r in summary["cases"]:
        if "skipped" in r:
            lines.append(f"{r['case']:>6} {r['n_ships']:>5}  skipped: {r['skipped']}")
            continue
        overhead = "-" if r["path_overhead"] is None else f"{100 * r['path_overhead']:.1f}"
        lines.append(
            f"{r['case']:>6} {r['n_ships']:>5} {'yes' if r['passed'] else 'no':>6} "
            f"{100 * r['pass_rate']:>6.1f} {100 * r['collision_rate']:>6.1f} "
            f"{r['closest_approach_L']:>9.2f} {overhead:>7}"
        )
    lines.append(
        f"passed {summary['cases_passed']} of {summary['cases_evaluated']} evaluated cases "
        f"({summary['cases_total']} in the file)"
    )
    return "\n".join(lines)
