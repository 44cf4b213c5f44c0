"""The peers in ``env_throughput.py``: VMAS and MPE2, raw and through torchrl's wrappers.

vmas and mpe2 are optional (the ``bench`` extra): they are imported where they are used, and
``env_throughput.py`` records a missing one under ``skipped``.
"""

from __future__ import annotations

import warnings

import numpy as np
import torch
from _harness import Call
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.libs.vmas import VmasEnv

VMAS_SCENARIO = "simple_speaker_listener"
VMAS_MAX_STEPS = 25
VMAS_OPTIONS = {"continuous_actions": True, "max_steps": VMAS_MAX_STEPS}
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
MPE2_MAX_CYCLES = 25  # the env's default episode length
MPE2_ACTION_POOL = 64


def make_vmas_torchrl(num_envs: int, device: torch.device, seed: int) -> VmasEnv:
    """torchrl's ``VmasEnv`` of the scenario, continuous actions."""
    return VmasEnv(VMAS_SCENARIO, num_envs=num_envs, device=device, seed=seed, **VMAS_OPTIONS)


def vmas_raw_stepper(num_envs: int, device: torch.device, seed: int, pool_size: int) -> Call:
    """One ``env.step`` of raw ``vmas.make_env`` per call, resets as ``VmasEnv`` does them."""
    import vmas

    env = vmas.make_env(VMAS_SCENARIO, num_envs=num_envs, device=device, seed=seed, **VMAS_OPTIONS)
    env.reset()
    g = torch.Generator().manual_seed(seed)
    pool = []
    for _ in range(pool_size):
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
        state["i"] = (state["i"] + 1) % pool_size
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


def mpe2_raw_stepper(seed: int) -> Call:
    """One PettingZoo parallel ``env.step`` per call; ``env.reset()`` once all agents are done."""
    env = _mpe2_env()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    pool = [
        {
            a: rng.uniform(env.action_space(a).low, env.action_space(a).high).astype(np.float32)
            for a in env.possible_agents
        }
        for _ in range(MPE2_ACTION_POOL)
    ]
    state = {"i": 0}

    def step() -> None:
        env.step(pool[state["i"]])
        state["i"] = (state["i"] + 1) % len(pool)
        if not env.agents:
            env.reset()

    return step


def make_mpe2_torchrl() -> PettingZooWrapper:
    """torchrl's ``PettingZooWrapper`` around the same MPE2 env."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "tested using version == 1.24.3"
        return PettingZooWrapper(env=_mpe2_env())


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
