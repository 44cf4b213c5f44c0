"""Env throughput of the ship scenarios next to VMAS and MPE2, in one run (SPEC Q4).

Measures env-steps/s: one step of a batch of B envs counts B env-steps. Everything runs in one
process on one device (CPU by default), float32, ``torch.set_num_threads(--threads)`` (2).

    python benchmarks/env_throughput.py            # the full run, < 8 min on 2 cores
    python benchmarks/env_throughput.py --quick    # smoke run: small sizes, short blocks
    python benchmarks/env_throughput.py --sizes 1,4096 --channel-sizes 4096 --out /tmp/bench

What is timed (all under ``torch.no_grad()``):

- ours: ``ShipNavigationEnv(num_envs=B)`` and ``ShipCollisionEnv(num_envs=B)`` with their default
  settings (seed 0), BARE (no channel transform) at every size. At ``--channel-sizes`` each env is
  also timed with a channel appended (``TransformedEnv(env, channel)``): perfect, blocked,
  BSC p_e = 0.1 (on an env built with ``binary_messages=True``) and AWGN snr_db = 10. The channel
  variants and their bare env(s) are timed in interleaved rounds (one block of each per round), so
  slow drifts of the machine hit all of them alike; the overhead of a channel is its median step
  time over the matching bare env's (BSC against the bare ``binary_messages=True`` env, the others
  against the bare default env) minus 1.
- VMAS ``simple_speaker_listener`` (continuous actions, ``max_steps=25`` = MPE's episode length)
  through torchrl's ``VmasEnv`` and through raw ``vmas.make_env`` (a list of per-agent action
  tensors into ``env.step``; done envs reset with ``env.reset()`` when all are done, else
  ``env.reset_at(i)``, as ``VmasEnv`` does), same sizes.
- MPE2 ``simple_speaker_listener_v4.parallel_env(continuous_actions=True)`` (default
  ``max_cycles=25``), one env: the raw PettingZoo parallel API (``env.step(action_dict)``, then
  ``env.reset()`` once ``env.agents`` is empty), and through torchrl's ``PettingZooWrapper``.

Stepping: every torchrl env (ours, VmasEnv, PettingZooWrapper) is stepped with
``env.step_and_maybe_reset`` (what a collector does), so resets of finished envs are part of the
cost. Actions come from a pool of ``ACTION_POOL`` random actions drawn once from the action spec
(seed 0) and cycled through: no sampling in the timed loop.

Timing: warm-up steps (≥ ``WARMUP_STEPS`` and ≥ ``WARMUP_S``), then ``--blocks`` blocks of the
same number of steps, each ≥ ``--block-time`` s and ≥ ``--min-steps`` steps; when it costs at most
``MAX_ROUNDED_BLOCK_S`` the block length is rounded up to a whole number of episodes (25 steps for
navigation / VMAS / MPE2, 40 for collision) so each block holds the same number of resets. Time by
``time.perf_counter``; the median block gives the time per step.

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
This is a benchmark, never a test (SPEC Q4).
"""

from __future__ import annotations

import argparse
import cProfile
import datetime as dt_
import importlib.metadata as md
import io
import json
import math
import os
import platform
import pstats
import statistics
import sys
import time
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path

import torch

from marine_rl.errors import ConfigError, check_device, check_output_dir

DEFAULT_SIZES = (1, 64, 1024, 4096, 16384)
DEFAULT_CHANNEL_SIZES = (4096,)
QUICK_SIZES = (1, 64)
QUICK_CHANNEL_SIZES = (64,)
ACTION_POOL = 8
WARMUP_STEPS = 3
WARMUP_S = 0.3
MAX_ROUNDED_BLOCK_S = 4.0
CONTENDED_CORES = 0.3  # other processes' load that marks a block as contended
VMAS_SCENARIO = "simple_speaker_listener"
VMAS_MAX_STEPS = 25
VMAS_NAME, VMAS_TORCHRL, VMAS_RAW = (
    "VMAS simple_speaker_listener",
    "torchrl VmasEnv",
    "vmas.make_env (raw)",
)
MPE2_NAME, MPE2_RAW, MPE2_TORCHRL = (
    "mpe2 simple_speaker_listener_v4",
    "PettingZoo parallel API (raw)",
    "torchrl PettingZooWrapper",
)
RESULTS_DIR = Path(__file__).resolve().parent / "results"
CHANNELS = ("perfect", "blocked", "bsc", "awgn")
BSC_P_E = 0.1
AWGN_SNR_DB = 10.0

Step = Callable[[], None]


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line (SPEC Q1)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parse_sizes(text: str) -> list[int]:
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a comma-separated list of integers >= 1"
        ) from None
    if any(s < 1 for s in sizes):
        raise argparse.ArgumentTypeError(f"{text!r}: every size must be an integer >= 1")
    return sizes


def _parser() -> argparse.ArgumentParser:
    p = _OneLineParser(
        prog="python benchmarks/env_throughput.py",
        description="Env-steps/s of the ship envs (bare and with channels), VMAS and MPE2.",
    )
    p.add_argument(
        "--sizes",
        type=_parse_sizes,
        default=None,
        help="comma-separated num_envs for our envs and VMAS (default 1,64,1024,4096,16384)",
    )
    p.add_argument(
        "--channel-sizes",
        type=_parse_sizes,
        default=None,
        help="num_envs at which channels are timed (default 4096; empty string: none)",
    )
    p.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:<i>")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    p.add_argument("--blocks", type=int, default=3, help="timing blocks per point (default 3)")
    p.add_argument(
        "--block-time", type=float, default=None, help="min seconds per block (default 1.0)"
    )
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
    p.add_argument(
        "--compile-sizes",
        type=_parse_sizes,
        default=[],
        help="also time our envs with compile_physics=True at these sizes (~1 min to compile each)",
    )
    p.add_argument("--no-peers", action="store_true", help="skip VMAS and MPE2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--out", type=Path, default=RESULTS_DIR, help="output directory (benchmarks/results)"
    )
    return p


def _check_args(args: argparse.Namespace) -> torch.device:
    """Fill the defaults (``--quick`` aware) and validate; raise ConfigError naming the flag."""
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
    if args.threads < 1:
        raise ConfigError(f"--threads={args.threads} is out of range: allowed >= 1")
    if args.blocks < 1:
        raise ConfigError(f"--blocks={args.blocks} is out of range: allowed >= 1")
    if args.min_steps < 1:
        raise ConfigError(f"--min-steps={args.min_steps} is out of range: allowed >= 1")
    if not (args.block_time > 0 and math.isfinite(args.block_time)):
        raise ConfigError(f"--block-time={args.block_time} is out of range: allowed > 0")
    if args.retries < 0:
        raise ConfigError(f"--retries={args.retries} is out of range: allowed >= 0")
    for flag in ("idle_wait", "patience"):
        value = getattr(args, flag)
        if not (value >= 0 and math.isfinite(value)):
            raise ConfigError(f"--{flag.replace('_', '-')}={value} is out of range: allowed >= 0")
    if args.profile_size < 1:
        raise ConfigError(f"--profile-size={args.profile_size} is out of range: allowed >= 1")
    device = check_device("--device", args.device)
    check_output_dir("--out", args.out)
    return device


# --------------------------------------------------------------------------------------------
# Steppers: each returns a closure doing one batched step (and the resets it triggers)


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def torchrl_stepper(env, seed: int) -> Step:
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


def make_ours(
    kind: str,
    num_envs: int,
    device: torch.device,
    seed: int,
    channel: str | None,
    compile_physics: bool = False,
):
    from torchrl.envs import TransformedEnv

    from marine_rl.comm.channels import (
        AWGNChannel,
        BinarySymmetricChannel,
        BlockedChannel,
        PerfectChannel,
    )
    from marine_rl.envs.collision import ShipCollisionEnv
    from marine_rl.envs.navigation import ShipNavigationEnv

    cls = ShipNavigationEnv if kind == "navigation" else ShipCollisionEnv
    binary = channel in ("bsc", "bare_binary")
    env = cls(
        num_envs=num_envs,
        binary_messages=binary,
        device=device,
        seed=seed,
        compile_physics=compile_physics,
    )
    if channel in (None, "bare_binary"):
        return env
    transform = {
        "perfect": lambda: PerfectChannel(),
        "blocked": lambda: BlockedChannel(),
        "bsc": lambda: BinarySymmetricChannel(BSC_P_E),
        "awgn": lambda: AWGNChannel(snr_db=AWGN_SNR_DB),
    }[channel]()
    return TransformedEnv(env, transform)


def make_vmas_torchrl(num_envs: int, device: torch.device, seed: int):
    from torchrl.envs.libs.vmas import VmasEnv

    return VmasEnv(
        VMAS_SCENARIO,
        num_envs=num_envs,
        device=device,
        continuous_actions=True,
        max_steps=VMAS_MAX_STEPS,
        seed=seed,
    )


def vmas_raw_stepper(num_envs: int, device: torch.device, seed: int) -> Step:
    import vmas

    env = vmas.make_env(
        VMAS_SCENARIO,
        num_envs=num_envs,
        device=device,
        continuous_actions=True,
        max_steps=VMAS_MAX_STEPS,
        seed=seed,
    )
    env.reset()
    g = torch.Generator().manual_seed(seed)
    pool = []
    for _ in range(ACTION_POOL):
        actions = []
        for space in env.action_space:
            low = torch.as_tensor(space.low, dtype=torch.float32)
            high = torch.as_tensor(space.high, dtype=torch.float32)
            u = torch.rand(num_envs, *space.shape, generator=g)
            actions.append((low + (high - low) * u).to(device))
        pool.append(actions)
    state = {"i": 0}

    def step() -> None:
        _, _, dones, _ = env.step(pool[state["i"]])
        state["i"] = (state["i"] + 1) % ACTION_POOL
        if bool(dones.any()):
            if bool(dones.all()):
                env.reset()
            else:
                for j in torch.nonzero(dones).flatten().tolist():
                    env.reset_at(j)

    return step


def _mpe2_env():
    from mpe2 import simple_speaker_listener_v4

    return simple_speaker_listener_v4.parallel_env(continuous_actions=True)


def mpe2_raw_stepper(seed: int) -> Step:
    import numpy as np

    env = _mpe2_env()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    pool = []
    for _ in range(64):
        pool.append(
            {
                a: rng.uniform(env.action_space(a).low, env.action_space(a).high).astype(np.float32)
                for a in env.possible_agents
            }
        )
    state = {"i": 0}

    def step() -> None:
        env.step(pool[state["i"]])
        state["i"] = (state["i"] + 1) % len(pool)
        if not env.agents:
            env.reset()

    return step


def make_mpe2_torchrl():
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "tested using version == 1.24.3"
        return PettingZooWrapper(env=_mpe2_env())


# --------------------------------------------------------------------------------------------
# Timing


_HZ = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _cpu_ticks() -> tuple[int, int] | None:
    """(busy ticks of the whole machine, ticks of this process) from /proc; None elsewhere."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
        v = [int(x) for x in fields]
        busy = v[0] + v[1] + v[2] + v[5] + v[6] + (v[7] if len(v) > 7 else 0)
        own = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        return busy, int(own[11]) + int(own[12])  # utime + stime
    except (OSError, ValueError, IndexError):
        return None


def _others_cores(t0: tuple[int, int] | None, t1: tuple[int, int] | None, wall: float) -> float:
    """Cores used by OTHER processes between two ``_cpu_ticks`` samples (-1: unknown)."""
    if t0 is None or t1 is None or wall <= 0:
        return -1.0
    return max(0.0, ((t1[0] - t0[0]) - (t1[1] - t0[1])) / _HZ / wall)


class Timer:
    """Warm-up, block calibration and timing, with a guard against other processes' load.

    The machine may be shared: before each point it waits (up to ``idle_wait`` s) until other
    processes use under ``busy_cores`` cores, and a block during which they used more is
    retried (up to ``retries`` times). Each block records the cores other processes used.
    """

    def __init__(
        self,
        device: torch.device,
        blocks: int,
        block_time: float,
        min_steps: int,
        busy_cores: float = CONTENDED_CORES,
        idle_wait: float = 20.0,
        retries: int = 2,
        patience: float = 120.0,
    ):
        self.device, self.blocks, self.block_time, self.min_steps = (
            device,
            blocks,
            block_time,
            min_steps,
        )
        self.busy_cores, self.idle_wait, self.retries = busy_cores, idle_wait, retries
        self.patience_left = patience  # idle waits and reruns of a run together, seconds

    def wait_idle(self) -> float:
        """Sleep until other processes use < ``busy_cores`` cores; return the seconds waited."""
        t_start = time.perf_counter()
        while True:
            a, t0 = _cpu_ticks(), time.perf_counter()
            time.sleep(0.25)
            others = _others_cores(a, _cpu_ticks(), time.perf_counter() - t0)
            waited = time.perf_counter() - t_start
            if others < self.busy_cores or waited >= min(self.idle_wait, self.patience_left):
                self.patience_left = max(0.0, self.patience_left - waited)
                return waited

    def warm(self, step: Step) -> float:
        """Warm-up; return the estimated seconds per step."""
        t0, n = time.perf_counter(), 0
        while n < WARMUP_STEPS or time.perf_counter() - t0 < WARMUP_S:
            step()
            n += 1
        _sync(self.device)
        # Re-estimate on a short clean run (the first warm-up steps carry one-off costs).
        n2 = max(1, n // 2)
        t0 = time.perf_counter()
        for _ in range(n2):
            step()
        _sync(self.device)
        return (time.perf_counter() - t0) / n2

    def steps_per_block(self, per_step: float, episode: int | None) -> int:
        steps = max(self.min_steps, math.ceil(self.block_time / max(per_step, 1e-9)))
        if episode:
            rounded = math.ceil(steps / episode) * episode
            if rounded * per_step <= max(MAX_ROUNDED_BLOCK_S, self.block_time):
                steps = rounded
        return steps

    def block(self, step: Step, steps: int) -> tuple[float, float, int, float]:
        """(s per step, cores used by others, reruns, process CPU s per step) of one block."""
        attempt = 0
        for attempt in range(self.retries + 1):  # noqa: B007 (returned below)
            a = _cpu_ticks()
            c0, t0 = time.process_time(), time.perf_counter()
            for _ in range(steps):
                step()
            _sync(self.device)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            others = _others_cores(a, _cpu_ticks(), wall)
            if others < self.busy_cores or self.patience_left <= 0:
                break
            self.patience_left = max(0.0, self.patience_left - wall)
        return wall / steps, others, attempt, cpu / steps

    def time_one(self, step: Step, batch: int, episode: int | None) -> dict:
        waited = self.wait_idle()
        per = self.warm(step)
        steps = self.steps_per_block(per, episode)
        blocks = [self.block(step, steps) for _ in range(self.blocks)]
        return _summary(blocks, steps, batch, waited)

    def time_interleaved(self, steps_by_name: dict[str, Step], batch: int, episode: int | None):
        """One block of each stepper per round, equal block lengths; median per stepper."""
        waited = self.wait_idle()
        pers = {name: self.warm(step) for name, step in steps_by_name.items()}
        steps = self.steps_per_block(max(pers.values()), episode)
        blocks: dict[str, list] = {name: [] for name in steps_by_name}
        for _ in range(self.blocks):
            for name, step in steps_by_name.items():
                blocks[name].append(self.block(step, steps))
        return {name: _summary(b, steps, batch, waited) for name, b in blocks.items()}


def _summary(blocks: list[tuple[float, float, int, float]], steps: int, batch: int, waited: float):
    times = [b[0] for b in blocks]
    others = [b[1] for b in blocks]
    med = statistics.median(times)
    cpu = statistics.median(b[3] for b in blocks)
    return {
        "num_envs": batch,
        "steps_per_block": steps,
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
        "block_retries": sum(b[2] for b in blocks),
        "contended": any(o >= CONTENDED_CORES for o in others),
        "idle_wait_s": round(waited, 2),
    }


def channel_call_cost(kind: str, num_envs: int, device: torch.device, seed: int, blocks: int):
    """Cost of the channel transform alone: ``channel._call(next_td)`` on a real step's output.

    Returns ``{channel: {"us_per_call": wall, "cpu_us_per_call": cpu}}`` (median of blocks of
    ≥ 0.2 s). The call overwrites the received messages in place, so repeating it on one
    tensordict does the same work each time.
    """
    out = {}
    for name in CHANNELS:
        env = make_ours(kind, num_envs, device, seed, name)
        env.set_seed(seed)
        td = env.reset()
        torch.manual_seed(seed)
        td.update(env.full_action_spec.rand())
        nxt = env.step(td).get("next")
        call = env.transform._call
        for _ in range(20):
            call(nxt)
        t0, n = time.perf_counter(), 0
        while time.perf_counter() - t0 < 0.05:
            call(nxt)
            n += 1
        reps = max(20, math.ceil(n * 0.2 / 0.05))
        walls, cpus = [], []
        for _ in range(blocks):
            c0, t0 = time.process_time(), time.perf_counter()
            for _ in range(reps):
                call(nxt)
            _sync(device)
            walls.append((time.perf_counter() - t0) / reps)
            cpus.append((time.process_time() - c0) / reps)
        out[name] = {
            "us_per_call": statistics.median(walls) * 1e6,
            "cpu_us_per_call": statistics.median(cpus) * 1e6,
            "calls_per_block": reps,
        }
    return out


# --------------------------------------------------------------------------------------------
# Profile of one collision step


def profile_collision_step(num_envs: int, device: torch.device, seed: int) -> dict:
    from torchrl.envs.utils import step_mdp

    from marine_rl.envs.collision import ShipCollisionEnv

    env = ShipCollisionEnv(num_envs=num_envs, device=device, seed=seed)
    td = env.reset()
    torch.manual_seed(seed)
    action = env.full_action_spec.rand()
    for _ in range(5):  # warm-up, and move away from the reset state
        td.update(action)
        td = step_mdp(env.step(td))
    td.update(action)
    # Unprofiled wall time of the same call (median of 5). No data-dependent branch in the step,
    # so stepping on from the current state costs the same as stepping from the profiled one.
    inputs = [td.clone() for _ in range(7)]  # cloned outside the timed / profiled calls
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        env.step(inputs.pop())
        _sync(device)
        walls.append(time.perf_counter() - t0)
    wall_ms = statistics.median(walls) * 1e3

    from torch.profiler import ProfilerActivity, profile

    activities = [ProfilerActivity.CPU]
    if device.type == "cuda":
        activities.append(ProfilerActivity.CUDA)
    with profile(activities=activities) as prof:
        env.step(inputs.pop())
        _sync(device)
    events = prof.key_averages()
    total_self_us = sum(e.self_cpu_time_total for e in events)
    aten_calls = sum(e.count for e in events if e.key.startswith("aten::"))
    to_calls = sum(e.count for e in events if e.key == "aten::to")
    top_ops = []
    for e in sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:15]:
        top_ops.append(
            {
                "op": e.key,
                "calls": e.count,
                "self_cpu_ms": e.self_cpu_time_total / 1e3,
                "self_cpu_pct": 100.0 * e.self_cpu_time_total / max(total_self_us, 1e-9),
                "cpu_total_ms": e.cpu_time_total / 1e3,
            }
        )
    cp = cProfile.Profile()
    one = inputs.pop()
    cp.enable()
    env.step(one)
    cp.disable()
    stats = pstats.Stats(cp, stream=io.StringIO())
    total_cp = max(stats.total_tt, 1e-9)
    rows = []
    for (file, line, func), (_cc, nc, tt, ct, _callers) in stats.stats.items():
        rows.append((ct, tt, nc, _short_path(file), line, func))
    rows.sort(reverse=True)
    top_funcs = [
        {
            "function": f"{path}:{line}({func})",
            "calls": nc,
            "cum_ms": ct * 1e3,
            "cum_pct": 100.0 * ct / total_cp,
            "self_ms": tt * 1e3,
        }
        for ct, tt, nc, path, line, func in rows
        if not func.startswith("<") or func == "<lambda>"
    ][:25]
    by_self = sorted(rows, key=lambda r: r[1], reverse=True)[:10]
    top_self = [
        {"function": f"{path}:{line}({func})", "calls": nc, "self_ms": tt * 1e3}
        for ct, tt, nc, path, line, func in by_self
    ]
    return {
        "env": f"ShipCollisionEnv(num_envs={num_envs}) default settings, bare",
        "call": "env.step(td) once (no reset), after 5 warm-up steps",
        "wall_ms_unprofiled_median_of_5": wall_ms,
        "torch_profiler": {
            "self_cpu_total_ms": total_self_us / 1e3,
            "aten_op_events_nested_included": aten_calls,
            # tensor-with-Python-scalar ops each convert a wrapped 0-dim scalar (aten::to)
            "aten_to_calls": to_calls,
            "top_ops_by_self_cpu": top_ops,
        },
        "cprofile": {
            "total_ms": total_cp * 1e3,
            "top_functions_by_cumulative": top_funcs,
            "top_functions_by_self": top_self,
        },
    }


def _short_path(file: str) -> str:
    for marker in ("site-packages/", "/work/main/"):
        if marker in file:
            return file.split(marker, 1)[1]
    return file


# --------------------------------------------------------------------------------------------
# Machine info and report


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(dist: str) -> str | None:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def machine_info(device: torch.device, threads: int) -> dict:
    info: dict = {
        "date_utc": dt_.datetime.now(dt_.UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        "torch_threads": threads,
        "device": str(device),
        "dtype": "float32",
        "versions": {
            d: _version(d)
            for d in ("torch", "torchrl", "tensordict", "vmas", "mpe2", "pettingzoo", "numpy")
        },
    }
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
        info["cuda"] = torch.version.cuda
    return info


def _fmt_rate(x: float | None) -> str:
    return "—" if x is None else f"{x:,.0f}"


def _fmt_ratio(x: float | None) -> str:
    if x is None:
        return "—"
    return f"{x:.3f}" if x < 0.1 else f"{x:.2f}"


def add_ratios(rows: list[dict]) -> None:
    """ours / VMAS at equal batch (VmasEnv and raw) and ours / mpe2 raw at batch 1.

    ``ratio_*`` compare wall-time rates; ``cpu_ratio_*`` compare rates per CPU second of this
    process (meaningful with one thread on a busy machine).
    """
    for field, prefix in (("env_steps_per_s", "ratio"), ("env_steps_per_cpu_s", "cpu_ratio")):
        rate = {(r["env"], r["interface"], r["num_envs"]): r[field] for r in rows}
        mpe = rate.get((MPE2_NAME, MPE2_RAW, 1))
        for r in rows:
            if not r["env"].startswith("Ship"):
                continue
            b, x = r["num_envs"], r[field]
            v_trl = rate.get((VMAS_NAME, VMAS_TORCHRL, b))
            v_raw = rate.get((VMAS_NAME, VMAS_RAW, b))
            r[f"{prefix}_to_vmas_torchrl"] = x / v_trl if v_trl else None
            r[f"{prefix}_to_vmas_raw"] = x / v_raw if v_raw else None
            r[f"{prefix}_to_mpe2_raw_batch1"] = x / mpe if (mpe and b == 1) else None


def _call_cost(c: dict) -> str:
    if "transform_call_us" not in c:
        return "—"
    return (
        f"{c['transform_call_us']:,.0f} wall / {c['transform_call_cpu_us']:,.0f} CPU "
        f"({c['transform_call_pct_of_bare_step_cpu']:.2f} %)"
    )


def _cpu_ratios(r: dict) -> str:
    if not r["env"].startswith("Ship"):
        return ""
    keys = ("cpu_ratio_to_vmas_torchrl", "cpu_ratio_to_vmas_raw", "cpu_ratio_to_mpe2_raw_batch1")
    return " / ".join(_fmt_ratio(r.get(k)) for k in keys)


def to_markdown(report: dict) -> str:
    info, rows = report["machine"], report["results"]
    v = info["versions"]
    where = info.get("gpu", info["cpu_model"])
    lines = [
        "# Env throughput: ship envs vs VMAS and MPE2",
        "",
        f"One process, device {info['device']} ({where}), {info['torch_threads']} torch "
        f"thread(s), float32; torch {v['torch']}, torchrl {v['torchrl']}, tensordict "
        f"{v['tensordict']}, vmas {v['vmas']}, mpe2 {v['mpe2']}, pettingzoo {v['pettingzoo']}; "
        f"{info['date_utc']}. Generated by `{report['command']}`.",
        "",
        "env-steps/s = num_envs / (median time of one batched step). torchrl envs are stepped "
        "with `env.step_and_maybe_reset` (resets included), actions cycled from a pre-drawn "
        "pool; median of "
        f"{report['settings']['blocks']} blocks (each ≥ {report['settings']['block_time_s']} s "
        f"and ≥ {report['settings']['min_steps']} steps, rounded to whole episodes when cheap).",
        "Ratios are ours / peer at equal num_envs (VMAS) or at one env (MPE2, raw API), from "
        "wall time. CPU ms / step is this process's CPU time (all threads) per step.",
        "The machine may be shared: before each point the run waits for other processes to go "
        f"idle, and reruns a block during which they used ≥ {CONTENDED_CORES} cores (up to "
        f"{report['settings']['retries']} times); `*` marks a point where a block stayed "
        "contended (see `others_cores_per_block` in the JSON).",
        "Note: one step of ours simulates 3 s (navigation) or 4 s (collision) of MMG "
        "hydrodynamics with 2 × 1.5 s / 3 × 1.33 s RK4 substeps per ship (error against the "
        "0.05 s reference: `integrator_accuracy.md`); one step of VMAS/MPE "
        "simulates 0.1 s of point-mass physics (one Euler substep).",
        "",
        "| env | interface | num_envs | ms / step | CPU ms / step | env-steps/s "
        "| ours / VMAS (VmasEnv) | ours / VMAS (raw) | ours / MPE2 (raw, 1 env) "
        "| same three, per CPU s |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        mark = " *" if r.get("contended") else ""
        lines.append(
            f"| {r['env']} | {r['interface']} | {r['num_envs']} "
            f"| {r['ms_per_step_median']:,.3f}{mark} | {r['cpu_ms_per_step_median']:,.3f} "
            f"| {_fmt_rate(r['env_steps_per_s'])} | {_fmt_ratio(r.get('ratio_to_vmas_torchrl'))} "
            f"| {_fmt_ratio(r.get('ratio_to_vmas_raw'))} "
            f"| {_fmt_ratio(r.get('ratio_to_mpe2_raw_batch1'))} | {_cpu_ratios(r)} |"
        )
    for s in report.get("skipped", []):
        lines.append(f"\nSkipped: {s}")
    if report["channels"]:
        lines += [
            "",
            "## Channel overhead",
            "",
            "`TransformedEnv(env, channel)` vs the bare env, timed in interleaved rounds in the "
            "same run (BSC p_e = 0.1 on a `binary_messages=True` env, compared with the bare "
            "binary env; the others with the bare default env). Overhead = channel median step "
            "time / bare median step time − 1 (wall, and from this process's CPU time). The last "
            "column times the channel transform alone (`channel._call` on a step's output, "
            "median µs per call, wall and CPU) and its CPU time as % of the bare step's.",
            "",
            "| env | num_envs | variant | ms / step | CPU ms / step | env-steps/s "
            "| overhead vs bare (wall) | overhead vs bare (CPU) | channel `_call` alone, µs "
            "(CPU, % of bare step CPU) |",
            "|---|---:|---|---:|---:|---:|---:|---:|---:|",
        ]
        for c in report["channels"]:
            ov, ovc = c.get("overhead_pct"), c.get("overhead_cpu_pct")
            ov_s = "—" if ov is None else f"{ov:+.1f} %"
            ovc_s = "—" if ovc is None else f"{ovc:+.1f} %"
            mark = " *" if c.get("contended") else ""
            lines.append(
                f"| {c['env']} | {c['num_envs']} | {c['variant']} | "
                f"{c['ms_per_step_median']:,.2f}{mark} | {c['cpu_ms_per_step_median']:,.2f} "
                f"| {_fmt_rate(c['env_steps_per_s'])} | {ov_s} | {ovc_s} | {_call_cost(c)} |"
            )
    prof = report.get("profile")
    if prof:
        tp, cp = prof["torch_profiler"], prof["cprofile"]
        lines += [
            "",
            "## Profile: one step of ShipCollisionEnv",
            "",
            f"{prof['env']}; {prof['call']}. Unprofiled wall time "
            f"{prof['wall_ms_unprofiled_median_of_5']:.1f} ms; torch.profiler self-CPU total "
            f"{tp['self_cpu_total_ms']:.1f} ms over {tp['aten_op_events_nested_included']} aten "
            f"op events (nested ones included; {tp['aten_to_calls']} of them `aten::to`, mostly "
            "the 0-dim conversion that every tensor-with-Python-scalar op does).",
            "",
            "| aten op | calls | self CPU ms | % of self CPU |",
            "|---|---:|---:|---:|",
        ]
        for o in tp["top_ops_by_self_cpu"][:12]:
            lines.append(
                f"| `{o['op']}` | {o['calls']} | {o['self_cpu_ms']:.2f} | {o['self_cpu_pct']:.1f} |"
            )
        lines += [
            "",
            f"cProfile of the same step (total {cp['total_ms']:.1f} ms, profiler overhead "
            "included), top Python functions by cumulative time:",
            "",
            "| function | calls | cumulative ms | % | self ms |",
            "|---|---:|---:|---:|---:|",
        ]
        for f in cp["top_functions_by_cumulative"][:20]:
            lines.append(
                f"| `{f['function']}` | {f['calls']} | {f['cum_ms']:.2f} | {f['cum_pct']:.1f} "
                f"| {f['self_ms']:.2f} |"
            )
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------


def _row(env: str, interface: str, res: dict) -> dict:
    return {"env": env, "interface": interface, **res}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        device = _check_args(args)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    torch.set_default_dtype(torch.float32)
    warnings.filterwarnings("ignore", category=UserWarning, module="torchrl")
    timer = Timer(
        device,
        args.blocks,
        args.block_time,
        args.min_steps,
        idle_wait=args.idle_wait,
        retries=args.retries,
        patience=args.patience,
    )
    started = time.perf_counter()
    info = machine_info(device, torch.get_num_threads())
    rows: list[dict] = []
    channels: list[dict] = []
    skipped: list[str] = []

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - started:7.1f} s] {msg}", flush=True)

    def record(env: str, interface: str, res: dict) -> None:
        rows.append(_row(env, interface, res))
        log(
            f"{env:<34} {interface:<30} B={res['num_envs']:>6} "
            f"{res['ms_per_step_median']:>10.3f} ms/step "
            f"{res['env_steps_per_s']:>14,.0f} env-steps/s "
            f"(others {max(res['others_cores_per_block']):.2f} cores)"
        )

    episode = {"navigation": 25, "collision": 40}
    names = {"navigation": "ShipNavigationEnv", "collision": "ShipCollisionEnv"}
    with torch.no_grad():
        # ---- ours, bare ---------------------------------------------------------------------
        for kind in ("navigation", "collision"):
            for b in args.sizes:
                step = torchrl_stepper(make_ours(kind, b, device, args.seed, None), args.seed)
                record(names[kind], "bare (no channel)", timer.time_one(step, b, episode[kind]))
                del step
                if b in args.compile_sizes:
                    env = make_ours(kind, b, device, args.seed, None, compile_physics=True)
                    step = torchrl_stepper(env, args.seed)
                    record(
                        names[kind],
                        "bare, compile_physics=True",
                        timer.time_one(step, b, episode[kind]),
                    )
                    del step, env
        # ---- ours, channels (interleaved with the bare envs) --------------------------------
        for kind in ("navigation", "collision"):
            for b in args.channel_sizes:
                variants = ["bare", "bare_binary", *CHANNELS]
                steppers = {
                    v: torchrl_stepper(
                        make_ours(kind, b, device, args.seed, None if v == "bare" else v),
                        args.seed,
                    )
                    for v in variants
                }
                res = timer.time_interleaved(steppers, b, episode[kind])
                del steppers
                calls = channel_call_cost(kind, b, device, args.seed, args.blocks)
                base = res["bare"]["ms_per_step_median"]
                base_bin = res["bare_binary"]["ms_per_step_median"]
                cbase = res["bare"]["cpu_ms_per_step_median"]
                cbase_bin = res["bare_binary"]["cpu_ms_per_step_median"]
                for v in variants:
                    r = res[v]
                    ref = None if v.startswith("bare") else (base_bin if v == "bsc" else base)
                    label = {
                        "bare": "bare",
                        "bare_binary": "bare, binary_messages=True",
                        "perfect": "+ PerfectChannel",
                        "blocked": "+ BlockedChannel",
                        "bsc": f"+ BinarySymmetricChannel(p_e={BSC_P_E}), binary env",
                        "awgn": f"+ AWGNChannel(snr_db={AWGN_SNR_DB:g})",
                    }[v]
                    entry = {
                        "env": names[kind],
                        "variant": label,
                        "channel": v,
                        **r,
                        "overhead_pct": None
                        if ref is None
                        else 100.0 * (r["ms_per_step_median"] / ref - 1.0),
                        "overhead_vs_default_bare_pct": 100.0
                        * (r["ms_per_step_median"] / base - 1.0),
                        "overhead_cpu_pct": None
                        if ref is None
                        else 100.0
                        * (
                            r["cpu_ms_per_step_median"] / (cbase_bin if v == "bsc" else cbase) - 1.0
                        ),
                    }
                    if v in calls:
                        ref_cpu = cbase_bin if v == "bsc" else cbase
                        entry["transform_call_us"] = calls[v]["us_per_call"]
                        entry["transform_call_cpu_us"] = calls[v]["cpu_us_per_call"]
                        entry["transform_call_pct_of_bare_step_cpu"] = (
                            100.0 * calls[v]["cpu_us_per_call"] / 1e3 / ref_cpu
                        )
                    channels.append(entry)
                    ov = entry["overhead_pct"]
                    log(
                        f"{names[kind]:<18} B={b:>6} {label:<48} "
                        f"{r['ms_per_step_median']:>9.2f} ms/step"
                        + ("" if ov is None else f"  overhead {ov:+.1f} %")
                    )
        # ---- peers --------------------------------------------------------------------------
        if args.no_peers:
            skipped.append("VMAS and MPE2 (--no-peers)")
        else:
            try:
                import vmas  # noqa: F401

                for b in args.sizes:
                    step = torchrl_stepper(make_vmas_torchrl(b, device, args.seed), args.seed)
                    record(
                        VMAS_NAME,
                        VMAS_TORCHRL,
                        timer.time_one(step, b, VMAS_MAX_STEPS),
                    )
                    step = vmas_raw_stepper(b, device, args.seed)
                    record(
                        VMAS_NAME,
                        VMAS_RAW,
                        timer.time_one(step, b, VMAS_MAX_STEPS),
                    )
                    del step
            except ImportError as err:
                skipped.append(f"VMAS: cannot import ({err})")
                log(skipped[-1])
            try:
                import mpe2  # noqa: F401

                step = mpe2_raw_stepper(args.seed)
                record(
                    MPE2_NAME,
                    MPE2_RAW,
                    timer.time_one(step, 1, 25),
                )
                step = torchrl_stepper(make_mpe2_torchrl(), args.seed)
                record(
                    MPE2_NAME,
                    MPE2_TORCHRL,
                    timer.time_one(step, 1, 25),
                )
            except ImportError as err:
                skipped.append(f"mpe2: cannot import ({err})")
                log(skipped[-1])
        add_ratios(rows)
        # ---- profile ------------------------------------------------------------------------
        profile = None
        if not args.no_profile:
            try:
                profile = profile_collision_step(args.profile_size, device, args.seed)
                log(
                    f"profiled one ShipCollisionEnv step at {args.profile_size} envs: "
                    f"{profile['wall_ms_unprofiled_median_of_5']:.1f} ms unprofiled"
                )
            except Exception:  # a profiler failure must not lose the timings
                skipped.append("profile failed: " + traceback.format_exc(limit=3))
                log(skipped[-1])

    argv_s = " ".join(sys.argv[1:] if argv is None else argv)
    report = {
        "command": f"python benchmarks/env_throughput.py {argv_s}".strip(),
        "machine": info,
        "settings": {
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
            "vmas": f"{VMAS_SCENARIO}, continuous_actions=True, max_steps={VMAS_MAX_STEPS}",
            "mpe2": "simple_speaker_listener_v4.parallel_env(continuous_actions=True), "
            "max_cycles=25 (default)",
            "ours": "default settings, seed 0; navigation: 12 RK4 substeps per step (3 s), "
            "episode 25 steps; collision: 16 RK4 substeps per step (4 s), episode <= 40 steps",
            "channels": {"bsc_p_e": BSC_P_E, "awgn_snr_db": AWGN_SNR_DB},
        },
        "results": rows,
        "channels": channels,
        "profile": profile,
        "skipped": skipped,
        "total_wall_s": time.perf_counter() - started,
        "patience_left_s": timer.patience_left,
    }
    json_path = args.out / "env_throughput.json"
    md_path = args.out / "env_throughput.md"
    json_path.write_text(json.dumps(report, indent=2) + "\n")
    md_path.write_text(to_markdown(report))
    log(f"wrote {json_path} and {md_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
