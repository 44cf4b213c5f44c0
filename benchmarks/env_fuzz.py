"""Fuzz the ship envs with extreme actions and check that nothing non-finite ever comes out.

    python benchmarks/env_fuzz.py [--ship-steps 10000000] [--num-envs 1024] [--out DIR]

Every case (scenario × fleet size) steps ``--num-envs`` envs with partial auto-resets under
five action patterns — uniform in [-1, 1], every sign combination at ±1, magnitudes of 1e6 (the
envs clamp), hard over to hard over every step, and zero revolutions with a random rudder — and
checks every floating-point entry of every step's output. The ship-steps (envs × ships × steps)
are split evenly over the cases. Writes ``env_fuzz.json`` and ``env_fuzz.md``.
"""

from __future__ import annotations

import time

import torch
from _harness import (
    add_run_args,
    benchmark_parser,
    check_min,
    machine_info,
    md_table,
    parse_checked,
    write_results,
)
from tensordict import TensorDictBase

from marine_rl.envs import make_env

CASES = [("navigation", 1), ("navigation", 3), ("collision", 2), ("collision", 4), ("collision", 6)]
COLUMNS = ("scenario", "n_ships", "num_envs", "steps")
PATTERNS = ("uniform", "corners", "huge", "hard_over", "no_revolutions")


def actions(pattern: str, spec, step: int, generator: torch.Generator) -> torch.Tensor:
    """One action tensor of ``spec``'s shape under ``pattern`` at ``step``."""
    shape, dev = spec.shape, spec.device
    u = torch.rand(shape, generator=generator, device=dev) * 2 - 1
    if pattern == "uniform":
        return u
    if pattern == "corners":
        return torch.sign(u)
    if pattern == "huge":
        return torch.sign(u) * 1e6
    if pattern == "hard_over":
        return torch.full(shape, 1.0 if step % 2 else -1.0, device=dev)
    out = u.clone()
    out[..., 0] = -1.0  # n_cmd = 0
    return out


def non_finite(td: TensorDictBase) -> list[str]:
    """Keys of the floating-point entries of ``td`` holding NaN or inf."""
    bad = []
    for key, value in td.items(True, True):
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            bad.append(str(key))
    return bad


def run_case(scenario: str, n_ships: int, num_envs: int, steps: int, seed: int) -> dict:
    env = make_env({"name": scenario, "n_ships": n_ships}, num_envs=num_envs, seed=seed)
    generator = torch.Generator().manual_seed(seed)
    groups = [k for k in env.full_action_spec.keys(True, True)]
    td = env.reset()
    bad: list[str] = []
    start = time.perf_counter()
    for step in range(steps):
        pattern = PATTERNS[(step // env.base_env.max_steps) % len(PATTERNS)]
        for key in groups:
            td.set(key, actions(pattern, env.full_action_spec[key], step, generator))
        out, td = env.step_and_maybe_reset(td)
        bad += [f"step {step} ({pattern}): {k}" for k in non_finite(out)]
    wall = time.perf_counter() - start
    return {
        "scenario": scenario,
        "n_ships": n_ships,
        "num_envs": num_envs,
        "steps": steps,
        "ship_steps": steps * num_envs * n_ships,
        "wall_s": round(wall, 2),
        "non_finite": bad[:20],
        "non_finite_count": len(bad),
    }


def main(argv: list[str] | None = None) -> None:
    parser = benchmark_parser("env_fuzz.py", __doc__.splitlines()[0])
    add_run_args(parser)
    parser.add_argument("--ship-steps", type=float, default=1e7, help="total ship-steps")
    parser.add_argument("--num-envs", type=int, default=1024)

    def check(args) -> None:
        check_min("--ship-steps", args.ship_steps, 1)
        check_min("--num-envs", args.num_envs, 1)

    args, device = parse_checked(parser, argv, check)
    torch.set_num_threads(1)
    per_case = args.ship_steps / len(CASES)
    rows = []
    for scenario, n in CASES:
        steps = max(1, round(per_case / (args.num_envs * n)))
        rows.append(run_case(scenario, n, args.num_envs, steps, args.seed))
        print(rows[-1], flush=True)
    total = sum(r["ship_steps"] for r in rows)
    data = {"machine": machine_info(device, "float32"), "patterns": PATTERNS, "cases": rows}
    data["ship_steps"] = total
    data["non_finite_count"] = sum(r["non_finite_count"] for r in rows)
    table = md_table(
        ["scenario", "ships", "envs", "steps", "ship-steps", "wall [s]", "non-finite"],
        "lrrrrrr",
        [
            [
                *(r[k] for k in COLUMNS[:4]),
                f"{r['ship_steps']:,}",
                r["wall_s"],
                r["non_finite_count"],
            ]
            for r in rows
        ],
    )
    text = [
        "# Env fuzz",
        "",
        f"{total:,} ship-steps under the patterns {', '.join(PATTERNS)};",
        f"non-finite values found: {data['non_finite_count']}.",
        "",
        *table,
        "",
    ]
    write_results(args.out, "env_fuzz", data, "\n".join(text))


if __name__ == "__main__":
    main()
