"""Frames/s of mpe2 speaker–listener as a batched TorchRL env: ours beside TorchRL's, in one run.

Interleaved rounds, one torch thread, ``--sizes`` envs each, stepped with
``env.step_and_maybe_reset`` and random actions from a pre-drawn pool (the 25-step episodes reset
as they end):

- :class:`~marine_rl.envs.libs.mpe.MPEBatchEnv` (``+scenario=mpe_speaker_listener``'s env);
- TorchRL's ``SerialEnv`` of ``PettingZooWrapper(mpe2, return_state=True)`` envs, the same
  specs and data (``tests/envs/libs/test_mpe.py``), what the scenario ran on before.

    python benchmarks/mpe_env.py --sizes 4,40
"""

from __future__ import annotations

import statistics
import warnings

import torch
from _harness import (
    Timer,
    add_block_args,
    add_int_list,
    benchmark_parser,
    machine_info,
    md_table,
    parse_checked,
    write_results,
)
from env_throughput import torchrl_stepper
from torchrl.envs import PettingZooWrapper, SerialEnv

from marine_rl.envs.libs.mpe import MPEBatchEnv, make_mpe2_env


def torchrl_serial(num_envs: int) -> SerialEnv:
    """TorchRL's own batching of mpe2: ``PettingZooWrapper`` envs in a ``SerialEnv``."""

    def make() -> PettingZooWrapper:
        with warnings.catch_warnings():  # "PettingZoo in TorchRL is tested using version …"
            warnings.simplefilter("ignore")
            return PettingZooWrapper(make_mpe2_env(25), return_state=True)

    return SerialEnv(num_envs, make)


def main(argv: list[str] | None = None) -> int:
    parser = benchmark_parser("mpe_env.py", __doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--idle-wait", type=float, default=20.0)
    add_int_list(parser, "--sizes", [4, 40], "numbers of envs")
    add_block_args(parser, 5, 1.0)
    args, _ = parse_checked(parser, argv)
    torch.set_num_threads(1)
    rows = []
    for n in args.sizes:
        steppers = {
            "MPEBatchEnv": torchrl_stepper(MPEBatchEnv(n), args.seed),
            "SerialEnv(PettingZooWrapper)": torchrl_stepper(torchrl_serial(n), args.seed),
        }
        timer = Timer(
            torch.device("cpu"), args.blocks, args.block_time, 10, idle_wait=args.idle_wait,
            retries=2, patience=120.0,
        )  # fmt: skip
        timings = timer.time_interleaved(steppers, None)
        fps = {
            name: n / statistics.median(b.wall_s for b in t.blocks) for name, t in timings.items()
        }
        busy = max(b.others_cores for t in timings.values() for b in t.blocks)
        rows.append(
            {
                "num_envs": n,
                "frames_per_s": fps,
                "ratio": fps["MPEBatchEnv"] / fps["SerialEnv(PettingZooWrapper)"],
                "others_cores_max": round(busy, 3),
            }
        )
    md = [
        "# mpe2 speaker–listener as a batched TorchRL env",
        "",
        f"`python benchmarks/mpe_env.py`: interleaved rounds of {args.blocks} blocks "
        f"(≥ {args.block_time} s each), 1 torch thread, median frames/s (one frame: one step of "
        "one env); `*`: other processes used ≥ 0.3 cores in a block.",
        "",
        *md_table(
            ("envs", "MPEBatchEnv", "SerialEnv(PettingZooWrapper)", "ratio", ""),
            "rrrrl",
            [
                (
                    r["num_envs"],
                    f"{r['frames_per_s']['MPEBatchEnv']:,.0f}",
                    f"{r['frames_per_s']['SerialEnv(PettingZooWrapper)']:,.0f}",
                    f"{r['ratio']:.2f}",
                    "*" if r["others_cores_max"] >= 0.3 else "",
                )
                for r in rows
            ],
        ),
    ]
    info = machine_info(torch.device("cpu"), "float32")
    write_results(args.out, "mpe_env", {"meta": info, "rows": rows}, "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
