"""What a run needs before it starts: the device it names and the memory its sizes imply.

The memory estimate measures one env step of the run's own scenario (a probe env of one env,
one random step: the TensorDict's bytes, ``next`` included) and scales it by what the run keeps:
the collected batch (``num_envs`` × episode length), the evaluation rollouts (episodes × length)
and the replay buffer (``min(buffer_size, frames)`` transitions, at most one step each). Their sum,
with a factor 2 for the intermediate tensors of a step, must fit in the memory the machine has
available (``MemAvailable``); else the field that dominates is named.
"""

from __future__ import annotations

from pathlib import Path

from marine_rl.config.run import RunConfig
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError, check_device

OVERHEAD = 2.0  # intermediate tensors of a step, allocator slack


def available_memory() -> int | None:
    """Bytes of memory available to a new process (``MemAvailable``), None where unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def step_bytes(run: RunConfig) -> int:
    """Bytes of one env step of the run's scenario and channel (one env; ``next`` included)."""
    env = make_env(run.scenario, run.channel, num_envs=1, seed=0, compile_kernels=False)
    td = env.rand_step(env.reset())
    return int(td.bytes())


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return ""


def check_resources(run: RunConfig, eval_episodes: int | None = None) -> None:
    """Raise :class:`ConfigError` if the device is missing or the memory would not suffice.

    ``eval_episodes``: the largest evaluation (default: the run's own evaluations).
    """
    check_device("device", run.device)
    available = available_memory()
    if available is None:
        return
    exp, per_step = run.experiment, step_bytes(run)
    steps = getattr(run.scenario, "max_steps", None) or getattr(run.scenario, "max_cycles", 1)
    episodes = eval_episodes or max(exp.eval_episodes, exp.final_eval_episodes)
    buffer = getattr(run.algo, "buffer_size", 0) if eval_episodes is None else 0
    terms = {
        "experiment.num_envs": (exp.num_envs or 1) * steps * per_step,
        "experiment.final_eval_episodes" if eval_episodes is None else "episodes": (
            episodes * steps * per_step
        ),
        "algo.buffer_size": min(buffer, exp.frames or 0) * per_step,
    }
    need = OVERHEAD * sum(terms.values())
    if need > available:
        field = max(terms, key=terms.get)
        ships = getattr(run.scenario, "n_ships", None)
        step = f" (one env step is {_size(per_step)}" + (
            f" with scenario.n_ships={ships})" if ships else ")"
        )
        raise ConfigError(
            f"{field}: the run needs about {_size(need)} of memory{step}, this machine has "
            f"{_size(available)} available: lower {field}"
            + (" or scenario.n_ships" if ships and ships > 8 else "")
        )
