"""Throughput of the batched MMG physics step: ship-steps per second.

One call is ``MMG.step(state, delta_cmd, n_cmd, duration=dt)``: one RK4 physics step of ``dt``
(0.25 s) for every ship in the batch. Eager PyTorch, no ``torch.compile``: this is the baseline.

    python benchmarks/dynamics_throughput.py                       # CPU, float32, 2 threads
    python benchmarks/dynamics_throughput.py --device cuda --sizes 1,1024,65536

States and commands are random but fixed (seed 0): ships at speed (0.6–1.5 m/s) drifting to
either side and turning either way, rudders anywhere in ±35° with hard-over commands to a random
side (so the rate limit is active), revolutions and their commands anywhere in [0, n_max].
For each size: warm-up calls, then ``--blocks`` timing blocks of equal length (each at least
``--block-time`` seconds and, over all blocks, at least 20 calls); the median block gives the
time per call. Results go to ``<out>/dynamics_throughput.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys

import torch
from _harness import (
    add_block_args,
    add_int_list,
    add_run_args,
    benchmark_parser,
    check_positive,
    machine_info,
    md_table,
    parse_checked,
    time_block,
    warm_up,
    write_results,
)

from marine_rl.dynamics.mmg import MMG
from marine_rl.dynamics.params import ShipParams
from marine_rl.errors import ConfigError

DEFAULT_SIZES = (1, 64, 1024, 4096, 16384)
PHYSICS_DT = 0.25  # s, the MMG model's default RK4 step
MIN_CALLS = 20
WARMUP_CALLS = 5
WARMUP_S = 0.25  # warm-up lasts at least this long and WARMUP_CALLS calls
MAX_CALLS_PER_BLOCK = 1 << 20
DTYPES = {"float32": torch.float32, "float64": torch.float64}


def _parser() -> argparse.ArgumentParser:
    parser = benchmark_parser(
        "dynamics_throughput.py",
        "Ship-steps/s of the batched MMG physics step (one RK4 step of dt per call).",
    )
    add_int_list(
        parser,
        "--sizes",
        list(DEFAULT_SIZES),
        "comma-separated numbers of ships (default 1,64,1024,4096,16384)",
    )
    parser.add_argument("--dtype", choices=sorted(DTYPES), default="float32")
    add_run_args(parser, threads=2)
    parser.add_argument("--ship", default="usv7", help="ship profile (default usv7)")
    parser.add_argument("--dt", type=float, default=PHYSICS_DT, help="physics step [s]")
    add_block_args(parser, blocks=7, block_time=0.25)
    return parser


def _check_args(args: argparse.Namespace) -> None:
    """Check the flags of this script only (the shared ones are checked by the harness)."""
    if not args.sizes:
        raise ConfigError("--sizes is empty: give at least one size")
    check_positive("--dt", args.dt)


def make_batch(
    params: ShipParams, n_ships: int, dtype: torch.dtype, device: torch.device, seed: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Random fixed states [n, 8] and commands [n] (see the module docstring)."""
    g = torch.Generator().manual_seed(seed)

    def uniform(low: float, high: float) -> torch.Tensor:
        return low + (high - low) * torch.rand(n_ships, generator=g, dtype=torch.float64)

    state = torch.stack(
        [
            uniform(-500.0, 500.0),  # x
            uniform(-500.0, 500.0),  # y
            uniform(-math.pi, math.pi),  # psi
            uniform(0.6, 1.5),  # u
            uniform(-0.15, 0.15),  # v: drift to either side (both C_2 and gamma_R branches)
            uniform(-0.06, 0.06),  # r: turning either way
            uniform(-params.delta_max, params.delta_max),  # delta
            uniform(0.0, params.n_max),  # n
        ],
        dim=-1,
    )
    side = torch.where(torch.rand(n_ships, generator=g) < 0.5, -1.0, 1.0).double()
    delta_cmd = side * params.delta_max  # hard over
    n_cmd = uniform(0.0, params.n_max)
    return (
        state.to(device=device, dtype=dtype),
        delta_cmd.to(device=device, dtype=dtype),
        n_cmd.to(device=device, dtype=dtype),
    )


def time_size(
    model: MMG,
    n_ships: int,
    dtype: torch.dtype,
    device: torch.device,
    blocks: int,
    block_time: float,
    seed: int,
) -> dict[str, float | int]:
    """Time per call of ``model.step`` for ``n_ships`` ships; median over ``blocks`` blocks."""
    state, delta_cmd, n_cmd = make_batch(model.params, n_ships, dtype, device, seed)
    dt = model.dt

    def call() -> torch.Tensor:
        # Every call starts from the same state, so each block times identical work.
        return model.step(state, delta_cmd, n_cmd, dt)

    warm_up(call, WARMUP_CALLS, WARMUP_S, device)
    if not bool(torch.isfinite(call()).all()):
        raise RuntimeError(f"non-finite state after one step at {n_ships} ships")

    # Calibrate calls per block: a block lasts >= block_time, all blocks together >= MIN_CALLS.
    calls = 1
    while True:
        elapsed = time_block(call, calls, device)[0] * calls
        if elapsed >= block_time or calls >= MAX_CALLS_PER_BLOCK:
            break
        calls = max(calls * 2, math.ceil(calls * block_time / max(elapsed, 1e-9) * 1.1))
    calls = max(calls, math.ceil(MIN_CALLS / blocks))

    per_call = [time_block(call, calls, device)[0] for _ in range(blocks)]
    median = statistics.median(per_call)
    return {
        "n_ships": n_ships,
        "calls_per_block": calls,
        "blocks": blocks,
        "us_per_call_median": median * 1e6,
        "us_per_call_min": min(per_call) * 1e6,
        "us_per_call_max": max(per_call) * 1e6,
        "ship_steps_per_s": n_ships / median,
        "simulated_ship_seconds_per_s": n_ships * dt / median,
    }


def to_markdown(info: dict[str, object], results: list[dict[str, float | int]]) -> str:
    """The results table, under a header naming the model, ship, dtype and machine."""
    where = info.get("gpu", info["cpu_model"])
    columns = (
        "ships",
        "µs per call (median)",
        "µs per call (best block)",
        "ship-steps/s",
        "simulated ship-s per s",
        "calls timed",
    )
    rows = [
        (
            r["n_ships"],
            f"{r['us_per_call_median']:,.1f}",
            f"{r['us_per_call_min']:,.1f}",
            f"{r['ship_steps_per_s']:,.0f}",
            f"{r['simulated_ship_seconds_per_s']:,.0f}",
            r["calls_per_block"] * r["blocks"],
        )
        for r in results
    ]
    lines = [
        "# MMG dynamics throughput",
        "",
        f"One call = one RK4 physics step of dt = {info['dt_s']} s for every ship "
        f"(`MMG.step`, eager PyTorch, no torch.compile), ship `{info['ship']}`, "
        f"{info['dtype']}, device {info['device']} ({where}), "
        f"{info['torch_threads']} torch thread(s), torch {info['torch']}, {info['date_utc']}.",
        "Ship-steps/s use the median block; a best block far below the median means other load "
        f"on the machine (1-min load average {info['load_average_1min_at_start']} at the start, "
        f"{info.get('load_average_1min_at_end', '?')} at the end). "
        "Generated by `python benchmarks/dynamics_throughput.py`.",
        "",
        *md_table(columns, "rrrrrr", rows),
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args, device = parse_checked(parser, argv, _check_args)
    try:
        params = ShipParams.load(args.ship)
    except ConfigError as err:
        parser.exit(2, f"error: {err}\n")
    torch.set_num_threads(args.threads)
    dtype = DTYPES[args.dtype]
    model = MMG(params, dt=args.dt)
    info = machine_info(
        device,
        args.dtype,
        torch=torch.__version__,
        dt_s=args.dt,
        integrator="RK4, one step per call",
        compiled=False,
        ship=params.name,
    )
    results = []
    with torch.inference_mode():
        for n_ships in args.sizes:
            r = time_size(model, n_ships, dtype, device, args.blocks, args.block_time, args.seed)
            results.append(r)
            print(
                f"{n_ships:>8} ships: {r['us_per_call_median']:>10.1f} µs/call "
                f"{r['ship_steps_per_s']:>14,.0f} ship-steps/s",
                flush=True,
            )
    info["load_average_1min_at_end"] = round(os.getloadavg()[0], 2)
    report = {"machine": info, "results": results}
    json_path, md_path = write_results(
        args.out, "dynamics_throughput", report, to_markdown(info, results)
    )
    print(f"wrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
