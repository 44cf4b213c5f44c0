"""Train: ``python -m marine_rl.train +scenario=collision +algo=maddpg [+channel=…] [key=value …]``.

Hydra composes ``conf/config.yaml`` with one file from each group; :mod:`marine_rl.config`
validates it. The loop: a TorchRL ``Collector`` gathers one episode-length batch from every env
(``reset_at_each_iter``: batches start from fresh episodes, which makes checkpoints exact), the
algorithm updates, and on their intervals the run evaluates on held-out seeds, logs to
TensorBoard and checkpoints. A checkpoint in the output dir is resumed; SIGTERM/SIGINT write one
and stop. Outputs (the Hydra run dir): ``config.yaml``, ``tb/`` events, ``checkpoint.pt``,
``eval.json``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from marine_rl.errors import ConfigError
from marine_rl.paths import CONF_DIR

# Heavy imports (torch, torchrl) live inside the functions so that a bad command line is
# answered at once, before any of them load.

GROUPS = ("scenario", "algo", "channel", "experiment")


# ---- building ---------------------------------------------------------------------------------
def _make_env(run, num_envs: int, seed: int):
    if run.scenario_name == "mpe_speaker_listener":
        from marine_rl.envs.mpe import make_mpe_env

        return make_mpe_env(run.scenario, num_envs=num_envs, device=run.device, seed=seed)
    from marine_rl.envs.factory import make_env

    return make_env(run.scenario, run.channel, num_envs=num_envs, device=run.device, seed=seed)


def build_components(raw: dict[str, Any], eval_episodes: int | None = None):
    """(run config, training env, evaluation env, algorithm) from a composed config dict."""
    import torch

    from marine_rl.algos import make_algo
    from marine_rl.config import build_run_config

    run = build_run_config(raw)
    exp = run.experiment
    torch.manual_seed(run.seed)  # network initialisation
    env = _make_env(run, exp.num_envs, run.seed)
    eval_env = _make_env(run, eval_episodes or exp.eval_episodes, exp.eval_seed + run.seed)
    algo = make_algo(run.algo, env, run.scenario_name, exp.frames, run.device)
    return run, env, eval_env, algo


# ---- checkpoint contents ----------------------------------------------------------------------
def _rng_state(env) -> dict[str, Any]:
    """torch's global RNG, the env's ``base_env.rng`` where it has one, the transforms' state.

    ``base_env.rng`` is whatever has ``get_state`` / ``set_state``: a torch generator for our
    envs, the mpe2 envs' numpy generators for ``mpe_speaker_listener``; an env without it stores
    ``None`` (a resumed run then draws other episodes than an uninterrupted one).
    """
    import torch

    rng = getattr(env.base_env, "rng", None)
    return {
        "torch": torch.get_rng_state(),
        "env": rng.get_state() if rng is not None else None,
        "transforms": env.transform.state_dict(),
    }


def _set_rng_state(env, state: dict[str, Any]) -> None:
    import torch

    torch.set_rng_state(state["torch"])
    rng = getattr(env.base_env, "rng", None)
    if rng is not None and state.get("env") is not None:
        rng.set_state(state["env"])
    env.transform.load_state_dict(state["transforms"])


def _buffer_state(algo) -> dict | None:
    buffer = getattr(algo, "buffer", None)
    if buffer is None or len(buffer) == 0:
        return None
    return {"size": len(buffer), "data": buffer.storage[: len(buffer)].to_dict()}


def _load_buffer(algo, state: dict | None) -> None:
    from tensordict import TensorDict

    if state is not None:
        algo.buffer.extend(TensorDict.from_dict(state["data"], batch_size=[state["size"]]))


# ---- logging ----------------------------------------------------------------------------------
class _Logger:
    """TensorBoard scalars and histograms through TorchRL's ``TensorboardLogger``."""

    def __init__(self, run_dir: Path):
        from torchrl.record.loggers import TensorboardLogger

        self.tb = TensorboardLogger(exp_name="tb", log_dir=str(run_dir))

    def scalars(self, values: dict[str, float], step: int) -> None:
        for name, value in values.items():
            if value is not None and math.isfinite(value):
                self.tb.log_scalar(name, float(value), step=step)

    def histogram(self, name: str, values, step: int) -> None:
        if values.numel():
            self.tb.experiment.add_histogram(name, values.detach().float().cpu(), global_step=step)

    def close(self) -> None:
        self.tb.experiment.flush()
        self.tb.experiment.close()


def _batch_stats(batch, scenario: str, reach_distance: float | None = None) -> dict[str, float]:
    """Training-episode statistics of a collected batch (episodes that ended in it).

    ``reach_distance``: the success radius of ``mpe_speaker_listener`` (``env.base_env``'s).
    """
    from marine_rl.metrics import MPE_SCENARIO, episode_reward_key, mpe_distance

    done = batch.get(("next", "done"))[..., 0]
    if not bool(done.any()):
        return {}
    out = {
        "train/episode_return": float(batch.get(episode_reward_key(batch))[..., 0, 0][done].mean())
    }
    if scenario == MPE_SCENARIO:
        final = mpe_distance(batch)[done]
        out["train/final_distance"] = float(final.mean())
        if reach_distance is not None:
            out["train/success_rate"] = float((final < reach_distance).float().mean())
        return out
    info = batch.get(("next", "ships", "info"))
    out["train/success_rate"] = float(info.get("reached").all(-1)[done].float().mean())
    if scenario == "collision":
        collided = info.get("collided")[..., 0][done]
        out["train/success_rate"] = float(
            (info.get("reached").all(-1)[done] & ~collided).float().mean()
        )
        out["train/collision_rate"] = float(collided.float().mean())
    return out


def _message_values(batch):
    keys = [k for k in batch.keys(True, True) if isinstance(k, tuple) and k[-1] == "message_sent"]
    return batch.get(keys[0]) if keys else None


# ---- the loop ---------------------------------------------------------------------------------
class _Stop:
    """Set by SIGTERM / SIGINT: the loop checkpoints and leaves at the next batch."""

    def __init__(self) -> None:
        self.requested = False
        self._previous = {}

    def __enter__(self) -> _Stop:
        for sig in (signal.SIGTERM, signal.SIGINT):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.requested = True

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _check_writable(run_dir: Path) -> None:
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ConfigError(
            f"experiment.output_dir={str(run_dir)!r} is not writable: {err.strerror}"
        ) from None


def train(raw: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """Train (or resume) the run described by ``raw`` in ``run_dir``; return the final eval."""
    import torch
    import yaml

    from marine_rl.checkpoint import BEST_NAME, CHECKPOINT_NAME, load_checkpoint
    from marine_rl.evaluate import evaluate_policy

    run, env, eval_env, algo = build_components(raw)
    exp = run.experiment
    torch.set_num_threads(exp.threads)
    ckpt_path = run_dir / CHECKPOINT_NAME
    resume = load_checkpoint(ckpt_path) if ckpt_path.exists() else None
    if resume is not None:
        old = resume["config"]
        for part in ("scenario", "algo"):
            if old[part]["name"] != getattr(run, part)["name"]:
                raise ConfigError(
                    f"checkpoint {str(ckpt_path)!r} is from {part} '{old[part]['name']}', this run "
                    f"is '{getattr(run, part)['name']}': use another experiment.output_dir"
                )
    _check_writable(run_dir)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(run.to_dict(), sort_keys=False))
    counters = {"frames": 0, "iterations": 0, "last_eval": 0, "last_checkpoint": 0}
    if resume is not None:
        algo.load_state_dict(resume["algo"])
        _load_buffer(algo, resume.get("buffer"))
        counters = resume["counters"]

    logger = _Logger(run_dir)
    summary: dict[str, Any] = {}
    if getattr(algo, "trainable", True) and counters["frames"] < exp.frames:
        summary = _loop(run, env, eval_env, algo, logger, run_dir, counters, resume)
    if counters["frames"] >= exp.frames or not getattr(algo, "trainable", True):
        final_env = _make_env(run, exp.final_eval_episodes, exp.eval_seed + run.seed + 1)
        summary, _, _ = evaluate_policy(
            final_env, algo.policy, run.scenario_name, exp.eval_seed + run.seed + 1
        )
        summary.update(frames=counters["frames"], scenario=run.scenario_name, algo=run.algo["name"])
        logger.scalars(
            {f"final/{k}": v for k, v in summary.items() if isinstance(v, int | float)},
            counters["frames"],
        )
        (run_dir / "eval.json").write_text(json.dumps(summary, indent=2))
        if exp.keep_best and (run_dir / BEST_NAME).is_file():
            algo.load_state_dict(load_checkpoint(run_dir / BEST_NAME)["algo"])
            best, _, _ = evaluate_policy(
                final_env, algo.policy, run.scenario_name, exp.eval_seed + run.seed + 1
            )
            best.update(
                frames=counters["best_frames"],
                selection_success_rate=counters["best_success"],
                selection_episodes=exp.eval_episodes,
                scenario=run.scenario_name,
                algo=run.algo["name"],
            )
            (run_dir / "eval_best.json").write_text(json.dumps(best, indent=2))
    logger.close()
    return summary


def _policy_payload(run, algo, frames: int) -> dict[str, Any]:
    """A checkpoint of the current policy alone (no replay buffer): what ``evaluate`` loads."""
    return {"config": run.to_dict(), "algo": algo.state_dict(), "buffer": None, "frames": frames}


def _loop(run, env, eval_env, algo, logger, run_dir, counters, resume) -> dict[str, Any]:
    from torchrl.collectors import Collector
    from tqdm import tqdm

    from marine_rl.checkpoint import BEST_NAME, CHECKPOINT_NAME, save_checkpoint
    from marine_rl.evaluate import evaluate_policy

    exp = run.experiment
    frames_per_batch = exp.num_envs * env.base_env.max_steps
    reach_distance = getattr(env.base_env, "reach_distance", None)  # mpe_speaker_listener
    remaining = exp.frames - counters["frames"]
    restore = [resume["rng"]] if resume is not None else []

    def pre_collect():  # restores the RNG states right before the first batch's reset
        if restore:
            _set_rng_state(env, restore.pop())

    collector = Collector(
        env,
        algo.explore_policy,
        frames_per_batch=frames_per_batch,
        total_frames=max(remaining, frames_per_batch),
        reset_at_each_iter=True,
        auto_register_policy_transforms=False,
        pre_collect_hook=pre_collect,
    )
    bar = tqdm(
        total=exp.frames,
        initial=counters["frames"],
        unit="frames",
        disable=not exp.progress,
        dynamic_ncols=True,
        file=sys.stderr,
    )
    summary: dict[str, Any] = {}
    t_last, f_last = time.perf_counter(), counters["frames"]
    with _Stop() as stop:
        for batch in collector:
            logs = algo.update(batch)
            counters["frames"] += batch.numel()
            counters["iterations"] += 1
            step = counters["frames"]
            now = time.perf_counter()
            stats = _batch_stats(batch, run.scenario_name, reach_distance)
            logger.scalars(
                {
                    **{f"loss/{k}": v for k, v in logs.items()},
                    **stats,
                    "perf/frames_per_s": (step - f_last) / max(now - t_last, 1e-9),
                },
                step,
            )
            t_last, f_last = now, step
            message = _message_values(batch)
            if message is not None:
                logger.scalars({"messages/norm_mean": float(message.norm(dim=-1).mean())}, step)
                logger.histogram("messages/values", message.flatten(), step)
            if step - counters["last_eval"] >= exp.eval_interval or step >= exp.frames:
                counters["last_eval"] = step
                summary, _, _ = evaluate_policy(
                    eval_env, algo.policy, run.scenario_name, exp.eval_seed + run.seed
                )
                logger.scalars(
                    {f"eval/{k}": v for k, v in summary.items() if isinstance(v, int | float)}, step
                )
                if exp.keep_best and summary["success_rate"] > counters.get("best_success", -1.0):
                    counters.update(best_success=summary["success_rate"], best_frames=step)
                    save_checkpoint(run_dir / BEST_NAME, _policy_payload(run, algo, step))
            bar.update(batch.numel())
            bar.set_postfix(
                ret=f"{stats.get('train/episode_return', float('nan')):.1f}",
                success=f"{summary.get('success_rate', float('nan')):.2f}",
            )
            finished = step >= exp.frames
            if (
                finished
                or stop.requested
                or step - counters["last_checkpoint"] >= exp.checkpoint_interval
            ):
                counters["last_checkpoint"] = step
                save_checkpoint(
                    run_dir / CHECKPOINT_NAME,
                    {
                        "config": run.to_dict(),
                        "algo": algo.state_dict(),
                        "buffer": _buffer_state(algo),
                        "rng": _rng_state(env),
                        "counters": dict(counters),
                        "frames": step,
                    },
                )
            if finished or stop.requested:
                break
    collector.shutdown()
    bar.close()
    return summary


# ---- command line -----------------------------------------------------------------------------
def _choices(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def check_overrides(argv: list[str]) -> None:
    """One-line errors for group overrides Hydra would answer with a traceback (SPEC Q1)."""
    for arg in argv:
        if arg.startswith("-") or "=" not in arg:
            continue
        key, value = arg.split("=", 1)
        bare = key.lstrip("+~")
        if bare in GROUPS:
            if not key.startswith("+") and bare != "experiment":
                raise ConfigError(
                    f"{arg}: write +{bare}={value} (the {bare} group is added, not overridden)"
                )
            if bare == "experiment" and not key.startswith("+"):
                continue
            choices = _choices(bare)
            for name in value.split(","):
                if name not in choices:
                    raise ConfigError(
                        f"{bare}={name!r} is unknown: choose one of {', '.join(choices)}"
                    )


def _run_from_hydra(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    raw = OmegaConf.to_container(cfg, resolve=True)
    out = (raw.get("experiment") or {}).get("output_dir") or HydraConfig.get().runtime.output_dir
    try:
        summary = train(raw, Path(out))
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    if summary:
        print(json.dumps(summary))


def main() -> None:
    """Entry point of ``python -m marine_rl.train``."""
    import hydra

    try:
        check_overrides(sys.argv[1:])
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    os.environ.setdefault("HYDRA_FULL_ERROR", "0")
    hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")(
        _run_from_hydra
    )()


if __name__ == "__main__":
    main()


__all__ = ["build_components", "check_overrides", "main", "train"]
