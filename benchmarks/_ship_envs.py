"""Our envs in ``env_throughput.py``: the ship scenarios, their channel variants and a profile.

Times are in the unit their key names (``_ms``, ``_us``), else seconds.
"""

from __future__ import annotations

import cProfile
import functools
import io
import math
import pstats
import statistics

import torch
from _harness import sync, time_block, warm_up
from torch.profiler import ProfilerActivity, profile
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import step_mdp

from marine_rl.comm.channels import (
    AWGNChannel,
    BinarySymmetricChannel,
    BlockedChannel,
    PerfectChannel,
)
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv

KINDS = ("navigation", "collision")
ENV_NAMES = {"navigation": "ShipNavigationEnv", "collision": "ShipCollisionEnv"}
EPISODE_STEPS = {"navigation": 25, "collision": 40}
CHANNELS = ("perfect", "blocked", "bsc", "awgn")
BSC_P_E = 0.1
AWGN_SNR_DB = 10.0
#: timed side by side: the bare envs (default and binary messages), then each channel
VARIANTS = ("bare", "bare_binary", *CHANNELS)
VARIANT_LABELS = {
    "bare": "bare",
    "bare_binary": "bare, binary_messages=True",
    "perfect": "+ PerfectChannel",
    "blocked": "+ BlockedChannel",
    "bsc": f"+ BinarySymmetricChannel(p_e={BSC_P_E}), binary env",
    "awgn": f"+ AWGNChannel(snr_db={AWGN_SNR_DB:g})",
}
CALL_WARMUP = 20  # untimed channel calls before the probe
CALL_PROBE_S = 0.05  # probe that sizes the channel-call blocks
CALL_BLOCK_S = 0.2  # channel-call block length (at least 20 calls)
PROFILE_WARMUP = 5  # steps before the profiled one


def make_ours(
    kind: str,
    num_envs: int,
    device: torch.device,
    seed: int,
    variant: str,
    compile_kernels: bool = True,
):
    """``kind`` (navigation / collision) bare, or with channel ``variant`` appended."""
    cls = ShipNavigationEnv if kind == "navigation" else ShipCollisionEnv
    env = cls(
        num_envs=num_envs,
        binary_messages=variant in ("bsc", "bare_binary"),
        device=device,
        seed=seed,
        compile_kernels=compile_kernels,
    )
    if variant in ("bare", "bare_binary"):
        return env
    transform = {
        "perfect": lambda: PerfectChannel(),
        "blocked": lambda: BlockedChannel(),
        "bsc": lambda: BinarySymmetricChannel(BSC_P_E),
        "awgn": lambda: AWGNChannel(snr_db=AWGN_SNR_DB),
    }[variant]()
    return TransformedEnv(env, transform)


def channel_call_cost(kind: str, num_envs: int, device: torch.device, seed: int, blocks: int):
    """Cost of the channel transform alone: ``channel._call(next_td)`` on a real step's output.

    Returns ``{channel: {"us_per_call": wall, "cpu_us_per_call": cpu, "calls_per_block": n}}``
    (median of blocks of >= ``CALL_BLOCK_S``). The call overwrites the received messages in
    place, so repeating it on one tensordict does the same work each time.
    """
    out = {}
    for name in CHANNELS:
        env = make_ours(kind, num_envs, device, seed, name)
        env.set_seed(seed)
        td = env.reset()
        torch.manual_seed(seed)
        td.update(env.full_action_spec.rand())
        call = functools.partial(env.transform._call, env.step(td).get("next"))
        warm_up(call, CALL_WARMUP, 0.0, device)
        probe = warm_up(call, 0, CALL_PROBE_S, device)
        reps = max(CALL_WARMUP, math.ceil(probe * CALL_BLOCK_S / CALL_PROBE_S))
        timed = [time_block(call, reps, device) for _ in range(blocks)]
        out[name] = {
            "us_per_call": statistics.median(wall for wall, _ in timed) * 1e6,
            "cpu_us_per_call": statistics.median(cpu for _, cpu in timed) * 1e6,
            "calls_per_block": reps,
        }
    return out


def channel_entries(env_name: str, timed: dict[str, dict], calls: dict[str, dict]) -> list[dict]:
    """Rows of the channel table: each variant's summary, overheads [%] and call cost.

    ``timed`` maps each of ``VARIANTS`` to its summary (interleaved timing); ``calls`` is
    ``channel_call_cost``. BSC compares with the bare binary env, the others with the bare one.
    """
    base = timed["bare"]["ms_per_step_median"]
    entries = []
    for variant in VARIANTS:
        r = timed[variant]
        ref = timed["bare_binary" if variant == "bsc" else "bare"]
        bare = variant.startswith("bare")
        entry = {
            "env": env_name,
            "variant": VARIANT_LABELS[variant],
            "channel": variant,
            **r,
            "overhead_pct": None
            if bare
            else 100.0 * (r["ms_per_step_median"] / ref["ms_per_step_median"] - 1.0),
            "overhead_vs_default_bare_pct": 100.0 * (r["ms_per_step_median"] / base - 1.0),
            "overhead_cpu_pct": None
            if bare
            else 100.0 * (r["cpu_ms_per_step_median"] / ref["cpu_ms_per_step_median"] - 1.0),
        }
        if variant in calls:
            entry["transform_call_us"] = calls[variant]["us_per_call"]
            entry["transform_call_cpu_us"] = calls[variant]["cpu_us_per_call"]
            entry["transform_call_pct_of_bare_step_cpu"] = (
                100.0 * calls[variant]["cpu_us_per_call"] / 1e3 / ref["cpu_ms_per_step_median"]
            )
        entries.append(entry)
    return entries


def profile_collision_step(num_envs: int, device: torch.device, seed: int) -> dict:
    """ONE ``ShipCollisionEnv.step`` under torch.profiler and cProfile, plus its wall time."""
    env = ShipCollisionEnv(num_envs=num_envs, device=device, seed=seed)
    td = env.reset()
    torch.manual_seed(seed)
    action = env.full_action_spec.rand()
    for _ in range(PROFILE_WARMUP):  # warm-up, and move away from the reset state
        td.update(action)
        td = step_mdp(env.step(td))
    td.update(action)
    # Unprofiled wall time of the same call (median of 5). No data-dependent branch in the step,
    # so stepping on from the current state costs the same as stepping from the profiled one.
    inputs = [td.clone() for _ in range(7)]  # cloned outside the timed / profiled calls
    walls = [time_block(lambda: env.step(inputs.pop()), 1, device)[0] for _ in range(5)]
    wall_ms = statistics.median(walls) * 1e3

    activities = [ProfilerActivity.CPU]
    if device.type == "cuda":
        activities.append(ProfilerActivity.CUDA)
    with profile(activities=activities) as prof:
        env.step(inputs.pop())
        sync(device)
    cp = cProfile.Profile()
    one = inputs.pop()
    cp.enable()
    env.step(one)
    cp.disable()
    return {
        "env": f"ShipCollisionEnv(num_envs={num_envs}) default settings, bare",
        "call": f"env.step(td) once (no reset), after {PROFILE_WARMUP} warm-up steps",
        "wall_ms_unprofiled_median_of_5": wall_ms,
        "torch_profiler": _aten_summary(prof.key_averages()),
        "cprofile": _python_summary(pstats.Stats(cp, stream=io.StringIO())),
    }


def _aten_summary(events) -> dict:
    """Self-CPU total [ms], op counts and the top 15 ops by self CPU time."""
    total_self_us = sum(e.self_cpu_time_total for e in events)
    top_ops = [
        {
            "op": e.key,
            "calls": e.count,
            "self_cpu_ms": e.self_cpu_time_total / 1e3,
            "self_cpu_pct": 100.0 * e.self_cpu_time_total / max(total_self_us, 1e-9),
            "cpu_total_ms": e.cpu_time_total / 1e3,
        }
        for e in sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:15]
    ]
    return {
        "self_cpu_total_ms": total_self_us / 1e3,
        "aten_op_events_nested_included": sum(
            e.count for e in events if e.key.startswith("aten::")
        ),
        # tensor-with-Python-scalar ops each convert a wrapped 0-dim scalar (aten::to)
        "aten_to_calls": sum(e.count for e in events if e.key == "aten::to"),
        "top_ops_by_self_cpu": top_ops,
    }


def _python_summary(stats: pstats.Stats) -> dict:
    """Total [ms], the top 25 functions by cumulative time and the top 10 by self time."""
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
        "total_ms": total_cp * 1e3,
        "top_functions_by_cumulative": top_funcs,
        "top_functions_by_self": top_self,
    }


def _short_path(file: str) -> str:
    for marker in ("site-packages/", "/work/main/"):
        if marker in file:
            return file.split(marker, 1)[1]
    return file
