"""Throughput of the batched MMG physics step (SPEC Q4): ship-steps per second.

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
import datetime as dt_
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import torch

from marine_rl.dynamics.mmg import MMG
from marine_rl.dynamics.params import ShipParams
from marine_rl.errors import ConfigError, check_device, check_output_dir

DEFAULT_SIZES = (1, 64, 1024, 4096, 16384)
PHYSICS_DT = 0.25  # s, the training physics step (SPEC D4)
MIN_CALLS = 20
WARMUP_CALLS = 5
WARMUP_S = 0.25  # warm-up lasts at least this long and WARMUP_CALLS calls
RESULTS_DIR = Path(__file__).resolve().parent / "results"
DTYPES = {"float32": torch.float32, "float64": torch.float64}


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line (SPEC Q1)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parse_sizes(text: str) -> list[int]:
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--sizes={text!r} must be a comma-separated list of integers >= 1"
        ) from None
    if not sizes or any(s < 1 for s in sizes):
        raise argparse.ArgumentTypeError(f"--sizes={text!r}: every size must be an integer >= 1")
    return sizes


def _parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="python benchmarks/dynamics_throughput.py",
        description="Ship-steps/s of the batched MMG physics step (one RK4 step of dt per call).",
    )
    parser.add_argument(
        "--sizes",
        type=_parse_sizes,
        default=list(DEFAULT_SIZES),
        help="comma-separated numbers of ships (default 1,64,1024,4096,16384)",
    )
    parser.add_argument("--dtype", choices=sorted(DTYPES), default="float32")
    parser.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:<i>")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--ship", default="usv7", help="ship profile (default usv7)")
    parser.add_argument("--dt", type=float, default=PHYSICS_DT, help="physics step [s]")
    parser.add_argument("--blocks", type=int, default=7, help="timing blocks per size (>= 1)")
    parser.add_argument(
        "--block-time", type=float, default=0.25, help="minimum seconds per timing block (> 0)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out",
        type=Path,
        default=RESULTS_DIR,
        help="output directory (default benchmarks/results)",
    )
    return parser


def _check_args(args: argparse.Namespace) -> torch.device:
    """Validate everything before any work starts; raise ConfigError naming the field."""
    if args.threads < 1:
        raise ConfigError(f"--threads={args.threads} is out of range: allowed >= 1")
    if args.blocks < 1:
        raise ConfigError(f"--blocks={args.blocks} is out of range: allowed >= 1")
    if not (args.block_time > 0 and math.isfinite(args.block_time)):
        raise ConfigError(f"--block-time={args.block_time} is out of range: allowed > 0")
    if not (args.dt > 0 and math.isfinite(args.dt)):
        raise ConfigError(f"--dt={args.dt} is out of range: allowed > 0")
    device = check_device("--device", args.device)
    check_output_dir("--out", args.out)
    return device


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


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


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
    # Every call starts from the same state, so each block times identical work.
    out = state
    t0, calls = time.perf_counter(), 0
    while calls < WARMUP_CALLS or time.perf_counter() - t0 < WARMUP_S:
        out = model.step(state, delta_cmd, n_cmd, dt)
        _sync(device)
        calls += 1
    if not bool(torch.isfinite(out).all()):
        raise RuntimeError(f"non-finite state after one step at {n_ships} ships")

    # Calibrate calls per block: a block lasts >= block_time, all blocks together >= MIN_CALLS.
    calls = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(calls):
            model.step(state, delta_cmd, n_cmd, dt)
        _sync(device)
        elapsed = time.perf_counter() - t0
        if elapsed >= block_time or calls >= 1 << 20:
            break
        calls = max(calls * 2, math.ceil(calls * block_time / max(elapsed, 1e-9) * 1.1))
    calls = max(calls, math.ceil(MIN_CALLS / blocks))

    per_call = []
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(calls):
            model.step(state, delta_cmd, n_cmd, dt)
        _sync(device)
        per_call.append((time.perf_counter() - t0) / calls)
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


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info(device: torch.device, threads: int, dtype: str, dt: float) -> dict[str, object]:
    info: dict[str, object] = {
        "date_utc": dt_.datetime.now(dt_.UTC).isoformat(timespec="seconds"),
        "torch": torch.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        "torch_threads": threads,
        "device": str(device),
        "dtype": dtype,
        "dt_s": dt,
        "integrator": "RK4, one step per call",
        "compiled": False,
    }
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
        info["cuda"] = torch.version.cuda
    return info


def to_markdown(info: dict[str, object], results: list[dict[str, float | int]]) -> str:
    where = info.get("gpu", info["cpu_model"])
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
        "| ships | µs per call (median) | µs per call (best block) | ship-steps/s "
        "| simulated ship-s per s | calls timed |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        lines.append(
            f"| {r['n_ships']} | {r['us_per_call_median']:,.1f} | {r['us_per_call_min']:,.1f} "
            f"| {r['ship_steps_per_s']:,.0f} | {r['simulated_ship_seconds_per_s']:,.0f} "
            f"| {r['calls_per_block'] * r['blocks']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        device = _check_args(args)
        params = ShipParams.load(args.ship)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    dtype = DTYPES[args.dtype]
    model = MMG(params, dt=args.dt)
    info = machine_info(device, torch.get_num_threads(), args.dtype, args.dt)
    info["ship"] = params.name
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
    json_path = args.out / "dynamics_throughput.json"
    md_path = args.out / "dynamics_throughput.md"
    json_path.write_text(json.dumps({"machine": info, "results": results}, indent=2) + "\n")
    md_path.write_text(to_markdown(info, results))
    print(f"wrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
