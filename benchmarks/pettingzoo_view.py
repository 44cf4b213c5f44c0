"""Steps/s of one env through the PettingZoo API: our view beside raw mpe2, in one run.

Interleaved rounds, one torch thread, single envs stepped with random actions from a pre-drawn
pool (resets included when every agent is done):

- ``ShipParallelEnv`` (our PettingZoo view) of navigation and collision;
- mpe2 ``simple_speaker_listener_v4`` through its own parallel API (raw) and through TorchRL's
  ``PettingZooWrapper``;
- our envs at one env through TorchRL (``env.step_and_maybe_reset``).

    python benchmarks/pettingzoo_view.py
"""

from __future__ import annotations

import statistics

import numpy as np
import torch
from _harness import (
    Timer,
    add_block_args,
    benchmark_parser,
    machine_info,
    md_table,
    parse_checked,
    write_results,
)
from _peers import make_mpe2_torchrl, mpe2_raw_stepper
from env_throughput import torchrl_stepper

from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.libs.pettingzoo import ShipParallelEnv
from marine_rl.envs.navigation import ShipNavigationEnv

POOL = 8


def view_stepper(scenario: str, seed: int):
    """One ``ShipParallelEnv.step`` per call; ``reset()`` once the episode is over."""
    env = ShipParallelEnv(scenario)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    pool = [
        {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        for _ in range(POOL)
    ]
    state = {"i": 0}

    def step() -> None:
        env.step(pool[state["i"]])
        state["i"] = (state["i"] + 1) % POOL
        if not env.agents:
            env.reset()

    return step


def main(argv: list[str] | None = None) -> int:
    parser = benchmark_parser("pettingzoo_view.py", __doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--idle-wait", type=float, default=20.0)
    add_block_args(parser, 5, 1.0)
    args, _ = parse_checked(parser, argv)
    torch.set_num_threads(1)
    steppers = {
        "mpe2 raw (PettingZoo API)": mpe2_raw_stepper(args.seed),
        "mpe2 through TorchRL PettingZooWrapper": torchrl_stepper(make_mpe2_torchrl(), args.seed),
        "ShipParallelEnv navigation (PettingZoo API)": view_stepper("navigation", args.seed),
        "ShipParallelEnv collision (PettingZoo API)": view_stepper("collision", args.seed),
        "ShipNavigationEnv, 1 env, through TorchRL": torchrl_stepper(
            ShipNavigationEnv(num_envs=1, seed=args.seed), args.seed
        ),
        "ShipCollisionEnv, 1 env, through TorchRL": torchrl_stepper(
            ShipCollisionEnv(num_envs=1, seed=args.seed), args.seed
        ),
    }
    timer = Timer(
        torch.device("cpu"), args.blocks, args.block_time, 10, idle_wait=args.idle_wait,
        retries=2, patience=120.0,
    )  # fmt: skip
    timings = timer.time_interleaved(steppers, None)
    rows = {}
    for name, t in timings.items():
        wall = statistics.median(b.wall_s for b in t.blocks)
        rows[name] = {
            "steps_per_s": 1.0 / wall,
            "ms_per_step": wall * 1e3,
            "others_cores_per_block": [round(b.others_cores, 3) for b in t.blocks],
        }
    raw = rows["mpe2 raw (PettingZoo API)"]["steps_per_s"]
    wrapped = rows["mpe2 through TorchRL PettingZooWrapper"]["steps_per_s"]
    for r in rows.values():
        r["vs_mpe2_raw"] = r["steps_per_s"] / raw
        r["vs_pettingzoo_wrapper"] = r["steps_per_s"] / wrapped
    cells = [
        (name, f"{r['ms_per_step']:.3f}", f"{r['steps_per_s']:,.0f}", f"{r['vs_mpe2_raw']:.2f}",
         f"{r['vs_pettingzoo_wrapper']:.2f}",
         "*" if max(r["others_cores_per_block"]) >= 0.3 else "")
        for name, r in rows.items()
    ]  # fmt: skip
    md = [
        "# One env through the PettingZoo API and through TorchRL",
        "",
        f"`python benchmarks/pettingzoo_view.py`: interleaved rounds of {args.blocks} blocks "
        f"(≥ {args.block_time} s each), 1 torch thread, median; `*`: other processes used ≥ 0.3 "
        "cores in a block.",
        "",
        *md_table(
            ("env", "ms / step", "steps/s", "/ mpe2 raw", "/ PettingZooWrapper", ""),
            "lrrrrl",
            cells,
        ),
    ]
    info = machine_info(torch.device("cpu"), "float32")
    write_results(args.out, "pettingzoo_view", {"meta": info, "rows": rows}, "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
