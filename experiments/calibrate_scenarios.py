"""Calibration of the two scenarios against their targets (docs/scenarios.md, Calibration).

Runs the PID baseline (paper §5.1) on seeded batches and reports, over ≥ 1000 episodes each:

- navigation: PID with the true target — success within ``max_steps`` (Wilson 95% interval),
  mean steps to goal, share of episodes where a wrong landmark was reached first; PID heading
  for a uniformly random landmark (the chance baseline, ≈ 1/M);
- collision: the goal-seeking PID that ignores the other ship — success and collision rate per
  encounter type (the label of the pair at the first step) and mean steps; the same PID with the
  ships made non-colliding (``collision_distance=1e-6, end_on_collision=False``): success and
  mean steps to goal per type when each ship sails alone.

Episodes: ``env.rollout(max_steps, policy, break_when_any_done=False, break_when_all_done=True)``
on ``num_envs = N``; each env contributes its FIRST episode (up to its first done step).

    python experiments/calibrate_scenarios.py   # -> experiments/results/calibration.json
    python experiments/calibrate_scenarios.py --episodes 2000 --seed 7 --out /tmp/cal.json
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import torch
import torchrl
from tensordict import TensorDictBase
from torchrl.envs import InitTracker, TransformedEnv

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.maritime.colregs import Encounter

Z95 = 1.959963984540054
TYPES = (Encounter.HEAD_ON, Encounter.CROSSING, Encounter.OVERTAKING)
DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "calibration.json"


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% by default)."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def rate(mask: torch.Tensor) -> dict:
    """A proportion with its Wilson 95% interval."""
    k, n = int(mask.sum()), int(mask.numel())
    lo, hi = wilson(k, n)
    return {"rate": k / n if n else math.nan, "ci95": [lo, hi], "k": k, "n": n}


def mean(x: torch.Tensor) -> float:
    return float(x.double().mean()) if x.numel() else math.nan


def first_episode(td: TensorDictBase) -> tuple[torch.Tensor, TensorDictBase]:
    """(index of the first done step [N], the ``next`` data at that step [N])."""
    done = td["next", "done"].squeeze(-1)  # [N, T]
    if not bool(done.any(-1).all()):
        raise RuntimeError("an env never finished its first episode: raise max_steps")
    first = done.to(torch.uint8).argmax(-1)
    rows = torch.arange(done.shape[0])
    return first, td["next"][rows, first]


def run(env, policy, max_steps: int) -> TensorDictBase:
    with torch.no_grad():
        return env.rollout(max_steps, policy, break_when_any_done=False, break_when_all_done=True)


def navigation(episodes: int, seed: int) -> dict:
    env = ShipNavigationEnv(episodes, seed=seed)
    env.set_seed(seed)
    M, T = env.n_landmarks, env.max_steps
    td = run(env, PIDPolicy(env), T)
    first, last = first_episode(td)
    success = last["terminated"].squeeze(-1)
    steps = (first + 1)[success]
    true = {
        "success": rate(success),
        "mean_steps_to_goal": mean(steps),
        "median_steps_to_goal": float(steps.double().median()) if steps.numel() else math.nan,
        "max_steps_to_goal": int(steps.max()) if steps.numel() else None,
        "wrong_landmark_first": rate(last["ships", "info", "wrong_landmark_first"].any(-1)),
        "mean_final_distance_m": mean(last["ships", "info", "distance"]),
    }

    env_r = TransformedEnv(ShipNavigationEnv(episodes, seed=seed + 1), InitTracker())
    env_r.set_seed(seed + 1)
    td = run(env_r, PIDPolicy(env_r.base_env, target="random", seed=seed + 2), T)
    first, last = first_episode(td)
    success = last["terminated"].squeeze(-1)
    random = {
        "success": rate(success),
        "chance_1_over_M": 1.0 / M,
        "mean_steps_to_goal": mean((first + 1)[success]),
        "wrong_landmark_first": rate(last["ships", "info", "wrong_landmark_first"].any(-1)),
    }
    return {
        "episodes": episodes,
        "seeds": {"true_target": seed, "random_target": [seed + 1, seed + 2]},
        "n_landmarks": M,
        "max_steps": T,
        "control_dt_s": env.control_dt,
        "pid_true_target": true,
        "pid_random_target": random,
    }


def per_type(encounter: torch.Tensor, fn) -> dict:
    out = {}
    for e in (*TYPES, Encounter.NONE):
        sel = encounter == int(e)
        if e is Encounter.NONE and not bool(sel.any()):
            continue
        out[e.name.lower()] = fn(sel)
    out["all"] = fn(torch.ones_like(encounter, dtype=torch.bool))
    return out


def collision(episodes: int, seed: int) -> dict:
    env = ShipCollisionEnv(episodes, seed=seed)
    env.set_seed(seed)
    T = env.max_steps
    td = run(env, PIDPolicy(env), T)
    encounter = td["ships", "info", "encounter"][:, 0, 0, 1]
    first, last = first_episode(td)
    collided = last["ships", "info", "collided"][:, 0]
    reached = last["ships", "info", "reached"].all(-1)
    success = reached & ~collided
    min_sep = last["ships", "info", "min_separation"][:, 0]

    def straight(sel: torch.Tensor) -> dict:
        return {
            "episodes": int(sel.sum()),
            "success": rate(success[sel]),
            "collision": rate(collided[sel]),
            "mean_steps": mean((first + 1)[sel]),
            "mean_steps_to_goal_success": mean((first + 1)[sel & success]),
            "median_min_separation_m": float(min_sep[sel].double().median())
            if bool(sel.any())
            else math.nan,
        }

    env_a = ShipCollisionEnv(
        episodes, seed=seed + 1, collision_distance=1e-6, end_on_collision=False
    )
    env_a.set_seed(seed + 1)
    td_a = run(env_a, PIDPolicy(env_a), T)
    encounter_a = td_a["ships", "info", "encounter"][:, 0, 0, 1]
    first_a, last_a = first_episode(td_a)
    success_a = last_a["ships", "info", "reached"].all(-1)
    # per ship: first step at which it is within the goal radius
    reached_t = td_a["next", "ships", "info", "reached"]  # [N, T, n]
    ship_steps = reached_t.to(torch.uint8).argmax(1) + 1  # [N, n], valid where reached
    ship_ok = reached_t.any(1)

    def alone(sel: torch.Tensor) -> dict:
        both = sel & success_a
        return {
            "episodes": int(sel.sum()),
            "success": rate(success_a[sel]),
            "mean_steps_to_goal": mean((first_a + 1)[both]),
            "max_steps_to_goal": int((first_a + 1)[both].max()) if bool(both.any()) else None,
            "mean_ship_steps_to_goal": mean(ship_steps[sel.unsqueeze(-1) & ship_ok]),
        }

    # |R_a - R_b| at the start: within ±radius_jitter, or a wide (bow-crossing) draw
    radius = td["ships", "info", "position"][:, 0].norm(dim=-1)
    gap = (radius[:, 0] - radius[:, 1]).abs()
    crossing = encounter == int(Encounter.CROSSING)
    groups = {
        "narrow": crossing & (gap <= env.encounter_cfg.radius_jitter + 1e-3),
        "wide": crossing & (gap > env.encounter_cfg.radius_jitter + 1e-3),
        "over_23.7m": crossing & (gap > 23.7),
    }
    by_gap = {
        k: {"episodes": int(m.sum()), "collision": rate(collided[m])} for k, m in groups.items()
    }
    return {
        "episodes": episodes,
        "seeds": {"straight": seed, "alone": seed + 1},
        "crossing_straight_by_radius_gap": by_gap,
        "max_steps": T,
        "control_dt_s": env.control_dt,
        "collision_distance_m": env.collision_distance,
        "pid_straight": per_type(encounter, straight),
        "pid_alone": per_type(encounter_a, alone),
    }


def control_step_sweep(episodes: int, seed: int) -> dict:
    """PID steps to goal against the control step (why these defaults: docs/scenarios.md)."""
    nav, col = {}, {}
    for dt in (2.0, 2.5, 3.0, 3.5, 4.0):
        env = ShipNavigationEnv(episodes, seed=seed, control_dt=dt)
        first, last = first_episode(run(env, PIDPolicy(env), env.max_steps))
        success = last["terminated"].squeeze(-1)
        nav[f"{dt:g}"] = {
            "success": rate(success)["rate"],
            "mean_steps_to_goal": mean((first + 1)[success]),
        }
    for dt in (3.0, 3.5, 4.0, 5.0):
        env = ShipCollisionEnv(
            episodes, seed=seed, control_dt=dt, collision_distance=1e-6, end_on_collision=False
        )
        first, last = first_episode(run(env, PIDPolicy(env), env.max_steps))
        success = last["ships", "info", "reached"].all(-1)
        steps = (first + 1)[success]
        env = ShipCollisionEnv(episodes, seed=seed + 1, control_dt=dt)
        td = run(env, PIDPolicy(env), env.max_steps)
        encounter = td["ships", "info", "encounter"][:, 0, 0, 1]
        collided = first_episode(td)[1]["ships", "info", "collided"][:, 0]
        col[f"{dt:g}"] = {
            "success": rate(success)["rate"],
            "mean_steps_to_goal": mean(steps),
            "max_steps_to_goal": int(steps.max()) if steps.numel() else None,
            "straight_collision": {
                e.name.lower(): rate(collided[encounter == int(e)])["rate"] for e in TYPES
            },
        }
    return {
        "episodes": episodes,
        "seed": seed,
        "navigation_pid": nav,
        "collision_pid_alone": col,
    }


def finite(obj):
    """NaN → None, so the file is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    return obj


def fmt_rate(r: dict) -> str:
    lo, hi = r["ci95"]
    return f"{r['rate']:.3f} [{lo:.3f}, {hi:.3f}]"


def markdown(res: dict) -> str:
    nav, col = res["navigation"], res["collision"]
    t, r = nav["pid_true_target"], nav["pid_random_target"]
    lines = [
        f"**Navigation** ({nav['episodes']} episodes per row, M = {nav['n_landmarks']}, "
        f"{nav['max_steps']} steps of {nav['control_dt_s']:g} s)",
        "",
        "| policy | success [95% CI] | mean steps to goal | wrong landmark first |",
        "|---|---|---|---|",
        f"| PID, true target | {fmt_rate(t['success'])} | {t['mean_steps_to_goal']:.2f} | "
        f"{fmt_rate(t['wrong_landmark_first'])} |",
        f"| PID, random landmark (1/M = {r['chance_1_over_M']:.3f}) | {fmt_rate(r['success'])} | "
        f"{r['mean_steps_to_goal']:.2f} | {fmt_rate(r['wrong_landmark_first'])} |",
        "",
        f"**Collision** ({col['episodes']} episodes per column, {col['max_steps']} steps of "
        f"{col['control_dt_s']:g} s, collision distance {col['collision_distance_m']:g} m)",
        "",
        "| encounter | episodes | straight PID: collision [95% CI] | success | mean steps | "
        "alone: episodes | success | mean steps to goal |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in col["pid_straight"]:
        s = col["pid_straight"][name]
        a = col["pid_alone"].get(name)
        alone = (
            f"{a['episodes']} | {fmt_rate(a['success'])} | {a['mean_steps_to_goal']:.2f}"
            if a
            else "— | — | —"
        )
        lines.append(
            f"| {name} | {s['episodes']} | {fmt_rate(s['collision'])} | "
            f"{s['success']['rate']:.3f} | {s['mean_steps']:.2f} | {alone} |"
        )
    gaps = col["crossing_straight_by_radius_gap"]
    lines += [
        "",
        "Crossing, straight PID, collision rate by |R_a − R_b|: "
        + ", ".join(
            f"{k} {v['collision']['rate']:.3f} (n={v['episodes']})" for k, v in gaps.items()
        ),
    ]
    sw = res.get("control_step_sweep")
    if sw:
        lines += [
            "",
            f"**Control step** (PID, {sw['episodes']} episodes per cell)",
            "",
            "| scenario | " + " | ".join(f"{dt} s" for dt in sw["navigation_pid"]) + " |",
            "|---|" + "---|" * len(sw["navigation_pid"]),
            "| navigation PID: mean steps to goal (success) | "
            + " | ".join(
                f"{v['mean_steps_to_goal']:.1f} ({v['success']:.3f})"
                for v in sw["navigation_pid"].values()
            )
            + " |",
            "",
            "| scenario | " + " | ".join(f"{dt} s" for dt in sw["collision_pid_alone"]) + " |",
            "|---|" + "---|" * len(sw["collision_pid_alone"]),
            "| collision PID alone: steps to goal, mean / max | "
            + " | ".join(
                f"{v['mean_steps_to_goal']:.1f} / {v['max_steps_to_goal']}"
                for v in sw["collision_pid_alone"].values()
            )
            + " |",
            "| collision PID straight: collision rate head-on / crossing / overtaking | "
            + " | ".join(
                " / ".join(f"{x:.2f}" for x in v["straight_collision"].values())
                for v in sw["collision_pid_alone"].values()
            )
            + " |",
        ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6000, help="episodes per measurement")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument(
        "--threads", type=int, default=1, help="torch CPU threads (results do not depend on it)"
    )
    ap.add_argument(
        "--sweep-episodes",
        type=int,
        default=2000,
        help="episodes per control step in the control-step sweep (0: skip it)",
    )
    args = ap.parse_args(argv)
    if args.episodes < 1000:
        print(
            f"error: --episodes={args.episodes} is out of range: allowed >= 1000", file=sys.stderr
        )
        return 2
    torch.manual_seed(args.seed)
    torch.set_num_threads(max(1, args.threads))
    t0 = time.perf_counter()
    res = {
        "command": " ".join(
            ["python experiments/calibrate_scenarios.py", *(sys.argv[1:] if argv is None else argv)]
        ),
        "versions": {
            "torch": torch.__version__,
            "torchrl": torchrl.__version__,
            "python": platform.python_version(),
        },
        "navigation": navigation(args.episodes, args.seed),
        "collision": collision(args.episodes, args.seed + 100),
    }
    if args.sweep_episodes:
        res["control_step_sweep"] = control_step_sweep(args.sweep_episodes, args.seed + 200)
    res["wall_s"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(finite(res), indent=2, allow_nan=False) + "\n")
    tmp.replace(args.out)
    print(markdown(res))
    print(f"\nwritten {args.out} in {res['wall_s']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
