"""Env throughput of the ship scenarios next to VMAS and MPE2, in one run.

Measures env-steps/s: one step of a batch of B envs counts B env-steps. Everything runs in one
process on one device (CPU by default), float32, ``torch.set_num_threads(--threads)`` (2).

    python benchmarks/env_throughput.py            # the full run (duration: README.md)
    python benchmarks/env_throughput.py --quick    # smoke run: small sizes, short blocks
    python benchmarks/env_throughput.py --sizes 1,4096 --channel-sizes 4096 --out /tmp/bench

What is timed (all under ``torch.no_grad()``):

- ours (``_ship_envs.py``): ``ShipNavigationEnv(num_envs=B)`` and ``ShipCollisionEnv(num_envs=B)``
  with their default settings (seed 0), BARE (no channel transform) at every size. At
  ``--channel-sizes`` each env is also timed with a channel appended
  (``TransformedEnv(env, channel)``): perfect, blocked, BSC p_e = 0.1 (on an env built with
  ``binary_messages=True``) and AWGN snr_db = 10. The channel variants and their bare env(s) are
  timed in interleaved rounds (one block of each per round), so slow drifts of the machine hit
  all of them alike; the overhead of a channel is its median step time over the matching bare
  env's (BSC against the bare ``binary_messages=True`` env, the others against the bare default
  env) minus 1.
- the peers (``_peers.py``): VMAS ``simple_speaker_listener`` (continuous actions,
  ``max_steps=25`` = MPE's episode length) through torchrl's ``VmasEnv`` and through raw
  ``vmas.make_env`` (a list of per-agent action tensors into ``env.step``; done envs reset with
  ``env.reset()`` when all are done, else ``env.reset_at(i)``, as ``VmasEnv`` does), same sizes;
  MPE2 ``simple_speaker_listener_v4.parallel_env(continuous_actions=True)`` (default
  ``max_cycles=25``), one env: the raw PettingZoo parallel API (``env.step(action_dict)``, then
  ``env.reset()`` once ``env.agents`` is empty), and through torchrl's ``PettingZooWrapper``.

Stepping: every torchrl env (ours, VmasEnv, PettingZooWrapper) is stepped with
``env.step_and_maybe_reset`` (what a collector does), so resets of finished envs are part of the
cost. Actions come from a pool of ``ACTION_POOL`` random actions drawn once from the action spec
(seed 0) and cycled through: no sampling in the timed loop.

Timing (``_harness.Timer``): warm-up steps (>= ``WARMUP_STEPS`` and >= ``WARMUP_S`` s), then
``--blocks`` blocks of the same number of steps, each >= ``--block-time`` s and >= ``--min-steps``
steps; when it costs at most ``MAX_ROUNDED_BLOCK_S`` s the block length is rounded up to a whole
number of episodes (25 steps for navigation / VMAS / MPE2, 40 for collision) so each block holds
the same number of resets. Time by ``time.perf_counter``; the median block gives the time per step.

Shared machines: before each point the run waits (``--idle-wait``) until other processes use
under ``CONTENDED_CORES`` cores, and reruns a block during which they used more (``--retries``),
all within ``--patience`` seconds per run. Every block records the cores other processes used
(``others_cores_per_block``, from /proc/stat); a point whose blocks stayed contended is flagged
``contended`` (``*`` in the markdown). With 2 intra-op threads the ship envs slow down far more
than the peers when another process takes a core, so contended numbers are not comparable.

Profile: ONE ``env.step`` of ``ShipCollisionEnv(num_envs=--profile-size)`` (4096) after warm-up,
under ``torch.profiler`` (top aten ops by self CPU time) and under ``cProfile`` (top Python
functions by cumulative time). ``--no-profile`` skips it.

Results go to ``<out>/env_throughput.json`` (with machine info) and ``<out>/env_throughput.md``.
This is a benchmark, never a test: performance is measured here, not in the test suite.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import traceback
import warnings

import _peers as peers
import torch
from _env_report import to_markdown
from _harness import (
    CONTENDED_CORES,
    WARMUP_S,
    WARMUP_STEPS,
    Call,
    Timer,
    Timing,
    add_block_args,
    add_int_list,
    add_run_args,
    benchmark_parser,
    check_min,
    machine_info,
    package_version,
    parse_checked,
    write_results,
)
from _ship_envs import (
    AWGN_SNR_DB,
    BSC_P_E,
    ENV_NAMES,
    EPISODE_STEPS,
    KINDS,
    VARIANTS,
    channel_call_cost,
    channel_entries,
    make_ours,
    profile_collision_step,
)

from marine_rl.errors import ConfigError

DEFAULT_SIZES = (1, 64, 1024, 4096, 16384)
DEFAULT_CHANNEL_SIZES = (4096,)
QUICK_SIZES = (1, 64)
QUICK_CHANNEL_SIZES = (64,)
ACTION_POOL = 8
VERSIONS_OF = ("torch", "torchrl", "tensordict", "vmas", "mpe2", "pettingzoo", "numpy")


def _parser() -> argparse.ArgumentParser:
    p = benchmark_parser(
        "env_throughput.py",
        "Env-steps/s of the ship envs (bare and with channels), VMAS and MPE2.",
    )
    add_int_list(
        p,
        "--sizes",
        None,
        "comma-separated num_envs for our envs and VMAS (default 1,64,1024,4096,16384)",
    )
    add_int_list(
        p,
        "--channel-sizes",
        None,
        "num_envs at which channels are timed (default 4096; empty string: none)",
    )
    add_run_args(p, threads=2)
    add_block_args(p, blocks=3, block_time=None)  # --block-time default: 1.0 (--quick: 0.2)
    p.add_argument("--min-steps", type=int, default=None, help="min steps per block (default 10)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: sizes 1,64, channels at 64, 0.2 s blocks, profile at 64 envs",
    )
    p.add_argument(
        "--idle-wait",
        type=float,
        default=20.0,
        help="max seconds to wait, before each point, for other processes to go idle (20)",
    )
    p.add_argument(
        "--patience",
        type=float,
        default=120.0,
        help="max seconds per run spent waiting for idle and rerunning contended blocks (120)",
    )
    p.add_argument(
        "--retries", type=int, default=2, help="reruns of a block that others contended (2)"
    )
    p.add_argument("--profile-size", type=int, default=None, help="num_envs profiled (4096)")
    p.add_argument("--no-profile", action="store_true", help="skip the one-step profile")
    add_int_list(
        p,
        "--eager-sizes",
        [],
        "also time our envs with compile_kernels=False (the eager fallback) at these sizes",
    )
    p.add_argument("--no-peers", action="store_true", help="skip VMAS and MPE2")
    return p


def _check_args(args: argparse.Namespace) -> None:
    """Fill the defaults (``--quick`` aware) and check the flags of this script only."""
    q = args.quick
    if args.sizes is None:
        args.sizes = list(QUICK_SIZES if q else DEFAULT_SIZES)
    if args.channel_sizes is None:
        args.channel_sizes = list(QUICK_CHANNEL_SIZES if q else DEFAULT_CHANNEL_SIZES)
    if args.block_time is None:
        args.block_time = 0.2 if q else 1.0
    if args.min_steps is None:
        args.min_steps = 3 if q else 10
    if args.profile_size is None:
        args.profile_size = 64 if q else 4096
    if not args.sizes:
        raise ConfigError("--sizes is empty: give at least one size")
    check_min("--min-steps", args.min_steps, 1)
    check_min("--retries", args.retries, 0)
    check_min("--idle-wait", args.idle_wait, 0)
    check_min("--patience", args.patience, 0)
    check_min("--profile-size", args.profile_size, 1)


def torchrl_stepper(env, seed: int) -> Call:
    """``env.step_and_maybe_reset`` with actions cycled from a pre-drawn pool."""
    env.set_seed(seed)
    td = env.reset()
    torch.manual_seed(seed)
    pool = [env.full_action_spec.rand() for _ in range(ACTION_POOL)]
    state = {"td": td, "i": 0}

    def step() -> None:
        td = state["td"]
        td.update(pool[state["i"]])
        state["i"] = (state["i"] + 1) % ACTION_POOL
        _, state["td"] = env.step_and_maybe_reset(td)

    return step


def summary(timing: Timing, batch: int) -> dict:
    """Times [ms] per step, env-steps/s and the contention record of one point."""
    times = [b.wall_s for b in timing.blocks]
    others = [b.others_cores for b in timing.blocks]
    med = statistics.median(times)
    cpu = statistics.median(b.cpu_s for b in timing.blocks)
    return {
        "num_envs": batch,
        "steps_per_block": timing.steps,
        "blocks": len(times),
        "ms_per_step_median": med * 1e3,
        "ms_per_step_min": min(times) * 1e3,
        "ms_per_step_max": max(times) * 1e3,
        "ms_per_step_blocks": [t * 1e3 for t in times],
        "env_steps_per_s": batch / med,
        # CPU time of this process (all its threads) per step, median block. With one thread
        # it is close to the uncontended wall time even on a busy machine; with more it also
        # counts the OpenMP workers' spinning.
        "cpu_ms_per_step_median": cpu * 1e3,
        "env_steps_per_cpu_s": batch / max(cpu, 1e-12),
        "others_cores_per_block": [round(o, 2) for o in others],
        "block_retries": sum(b.reruns for b in timing.blocks),
        "contended": any(o >= CONTENDED_CORES for o in others),
        "idle_wait_s": round(timing.idle_wait_s, 2),
    }


class Run:
    """One benchmark run: the timer, the rows gathered so far and a timestamped log."""

    def __init__(self, args: argparse.Namespace, device: torch.device):
        self.args, self.device = args, device
        self.timer = Timer(
            device,
            args.blocks,
            args.block_time,
            args.min_steps,
            idle_wait=args.idle_wait,
            retries=args.retries,
            patience=args.patience,
        )
        self.started = time.perf_counter()
        self.rows: list[dict] = []
        self.channels: list[dict] = []
        self.skipped: list[str] = []

    def log(self, msg: str) -> None:
        print(f"[{time.perf_counter() - self.started:7.1f} s] {msg}", flush=True)

    def skip(self, reason: str) -> None:
        self.skipped.append(reason)
        self.log(reason)

    def measure(self, env: str, interface: str, step: Call, batch: int, episode: int) -> None:
        """Time one stepper and record it as a results row."""
        res = summary(self.timer.time_one(step, episode), batch)
        self.rows.append({"env": env, "interface": interface, **res})
        self.log(
            f"{env:<34} {interface:<30} B={res['num_envs']:>6} "
            f"{res['ms_per_step_median']:>10.3f} ms/step "
            f"{res['env_steps_per_s']:>14,.0f} env-steps/s "
            f"(others {max(res['others_cores_per_block']):.2f} cores)"
        )

    def time_ours_bare(self) -> None:
        """Both scenarios bare at every size (and eager at ``--eager-sizes``)."""
        a = self.args
        for kind in KINDS:
            for b in a.sizes:
                interfaces = {True: "bare (no channel)"}
                if b in a.eager_sizes:
                    interfaces[False] = "bare, compile_kernels=False"
                for compiled, interface in interfaces.items():
                    env = make_ours(kind, b, self.device, a.seed, "bare", compile_kernels=compiled)
                    step = torchrl_stepper(env, a.seed)
                    self.measure(ENV_NAMES[kind], interface, step, b, EPISODE_STEPS[kind])
                    del step, env

    def time_channels(self) -> None:
        """Each channel variant at ``--channel-sizes``, interleaved with the bare envs."""
        a = self.args
        for kind in KINDS:
            for b in a.channel_sizes:
                steppers = {
                    v: torchrl_stepper(make_ours(kind, b, self.device, a.seed, v), a.seed)
                    for v in VARIANTS
                }
                timings = self.timer.time_interleaved(steppers, EPISODE_STEPS[kind])
                del steppers
                timed = {v: summary(t, b) for v, t in timings.items()}
                calls = channel_call_cost(kind, b, self.device, a.seed, a.blocks)
                for entry in channel_entries(ENV_NAMES[kind], timed, calls):
                    self.channels.append(entry)
                    ov = entry["overhead_pct"]
                    self.log(
                        f"{ENV_NAMES[kind]:<18} B={b:>6} {entry['variant']:<48} "
                        f"{entry['ms_per_step_median']:>9.2f} ms/step"
                        + ("" if ov is None else f"  overhead {ov:+.1f} %")
                    )

    def time_peers(self) -> None:
        """VMAS at every size and MPE2 at one env; a missing package is skipped."""
        a = self.args
        try:
            import vmas  # noqa: F401

            for b in a.sizes:
                step = torchrl_stepper(peers.make_vmas_torchrl(b, self.device, a.seed), a.seed)
                self.measure(peers.VMAS_NAME, peers.VMAS_TORCHRL, step, b, peers.VMAS_MAX_STEPS)
                step = peers.vmas_raw_stepper(b, self.device, a.seed, ACTION_POOL)
                self.measure(peers.VMAS_NAME, peers.VMAS_RAW, step, b, peers.VMAS_MAX_STEPS)
                del step
        except ImportError as err:
            self.skip(f"VMAS: cannot import ({err})")
        try:
            import mpe2  # noqa: F401

            episode = peers.MPE2_MAX_CYCLES
            step = peers.mpe2_raw_stepper(a.seed)
            self.measure(peers.MPE2_NAME, peers.MPE2_RAW, step, 1, episode)
            step = torchrl_stepper(peers.make_mpe2_torchrl(), a.seed)
            self.measure(peers.MPE2_NAME, peers.MPE2_TORCHRL, step, 1, episode)
        except ImportError as err:
            self.skip(f"mpe2: cannot import ({err})")

    def profile(self) -> dict | None:
        """The one-step profile; a failure is recorded under ``skipped``, not raised."""
        try:
            prof = profile_collision_step(self.args.profile_size, self.device, self.args.seed)
        except Exception:  # a profiler failure must not lose the timings
            self.skip("profile failed: " + traceback.format_exc(limit=3))
            return None
        self.log(
            f"profiled one ShipCollisionEnv step at {self.args.profile_size} envs: "
            f"{prof['wall_ms_unprofiled_median_of_5']:.1f} ms unprofiled"
        )
        return prof


def _settings(args: argparse.Namespace) -> dict:
    return {
        "sizes": args.sizes,
        "channel_sizes": args.channel_sizes,
        "blocks": args.blocks,
        "block_time_s": args.block_time,
        "min_steps": args.min_steps,
        "retries": args.retries,
        "idle_wait_s": args.idle_wait,
        "patience_s": args.patience,
        "contended_cores": CONTENDED_CORES,
        "warmup": f">= {WARMUP_STEPS} steps and >= {WARMUP_S} s, then a re-estimate",
        "action_pool": ACTION_POOL,
        "stepping": "env.step_and_maybe_reset for every torchrl env; raw APIs as documented",
        "grad": "torch.no_grad()",
        "vmas": f"{peers.VMAS_SCENARIO}, continuous_actions=True, max_steps={peers.VMAS_MAX_STEPS}",
        "mpe2": "simple_speaker_listener_v4.parallel_env(continuous_actions=True), "
        f"max_cycles={peers.MPE2_MAX_CYCLES} (default)",
        "ours": "default settings, seed 0; navigation: 12 RK4 substeps per step (3 s), "
        "episode 25 steps; collision: 16 RK4 substeps per step (4 s), episode <= 40 steps",
        "channels": {"bsc_p_e": BSC_P_E, "awgn_snr_db": AWGN_SNR_DB},
    }


def main(argv: list[str] | None = None) -> int:
    args, device = parse_checked(_parser(), argv, _check_args)
    torch.set_num_threads(args.threads)
    torch.set_default_dtype(torch.float32)
    warnings.filterwarnings("ignore", category=UserWarning, module="torchrl")
    run = Run(args, device)
    info = machine_info(device, "float32", versions={d: package_version(d) for d in VERSIONS_OF})
    profile = None
    with torch.no_grad():
        run.time_ours_bare()
        run.time_channels()
        if args.no_peers:
            run.skipped.append("VMAS and MPE2 (--no-peers)")
        else:
            run.time_peers()
        peers.add_ratios(run.rows)
        if not args.no_profile:
            profile = run.profile()

    argv_s = " ".join(sys.argv[1:] if argv is None else argv)
    report = {
        "command": f"python benchmarks/env_throughput.py {argv_s}".strip(),
        "machine": info,
        "settings": _settings(args),
        "results": run.rows,
        "channels": run.channels,
        "profile": profile,
        "skipped": run.skipped,
        "total_wall_s": time.perf_counter() - run.started,
        "patience_left_s": run.timer.patience_left,
    }
    json_path, md_path = write_results(args.out, "env_throughput", report, to_markdown(report))
    run.log(f"wrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
