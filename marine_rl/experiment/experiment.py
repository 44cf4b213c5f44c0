"""``Experiment``: one run — build it from a config, train it, evaluate it, checkpoint it.

The loop: a TorchRL ``Collector`` gathers one episode-length batch from every env
(``reset_at_each_iter``: batches start from fresh episodes, which makes checkpoints exact), the
algorithm updates, and on their intervals the run evaluates on held-out seeds, logs and
checkpoints. A checkpoint in the run directory is resumed; SIGTERM/SIGINT write one and stop.
Outputs: ``config.yaml``, ``tb/`` (and ``csv/``) logs, ``checkpoint.pt``, ``eval.json``.

    from marine_rl import Experiment
    exp = Experiment.from_overrides(["+scenario=navigation", "+algo=maddpg"], run_dir="runs/nav")
    summary = exp.run()
"""

from __future__ import annotations

import json
import shutil
import signal
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
import yaml
from torchrl.collectors import Collector
from tqdm import tqdm

from marine_rl.algos import Algorithm, make_algo
from marine_rl.config.run import (
    RESUMABLE_FIELDS,
    RunConfig,
    build_run_config,
    default_threads,
    upgrade_saved,
)
from marine_rl.config.store import compose_run
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError, check_output_dir
from marine_rl.experiment.checkpoint import (
    BEST_NAME,
    CHECKPOINT_NAME,
    load_buffer,
    load_checkpoint,
    prune_buffers,
    save_buffer,
    save_checkpoint,
)
from marine_rl.experiment.evaluation import evaluate_policy, group_returns
from marine_rl.experiment.lock import RunLock
from marine_rl.experiment.loggers import LOG, RunLogger
from marine_rl.experiment.resources import check_resources
from marine_rl.resources import find_model
from marine_rl.viz import animate_episode, plot_episode


class RunInterrupted(Exception):
    """SIGTERM / SIGINT stopped the run after it checkpointed (``signal``, frames done)."""

    def __init__(self, signum: int, frames: int, total: int, run_dir: Path):
        self.signal, self.frames, self.total, self.run_dir = signum, frames, total, run_dir
        name = signal.Signals(signum).name
        super().__init__(f"stopped by {name} at frame {frames}/{total}; checkpoint in {run_dir}")


class _Stop:
    """Set by SIGTERM / SIGINT: the loop checkpoints and leaves at the next batch."""

    def __init__(self) -> None:
        self.requested = False
        self.signal = 0
        self._previous = {}

    def __enter__(self) -> _Stop:
        for sig in (signal.SIGTERM, signal.SIGINT):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        self.requested, self.signal = True, signum

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def check_resumable(old: dict[str, Any], run: RunConfig, path: Path) -> None:
    """Refuse to resume a checkpoint whose config differs from ``run`` outside the budget,
    evaluation and logging fields, naming every difference in one line."""
    try:
        before = _leaves(build_run_config(upgrade_saved(old)).to_dict())
    except ConfigError as err:
        raise ConfigError(f"checkpoint {str(path)!r} has an invalid config: {err}") from None
    after = _leaves(run.to_dict())
    # plus the kernels switch: compiled and eager steps agree within float tolerance
    allowed = {f"experiment.{name}" for name in RESUMABLE_FIELDS} | {"scenario.compile_kernels"}
    changed = [
        f"{key} {before.get(key)!r} -> {after.get(key)!r}"
        for key in sorted(set(before) | set(after))
        if key not in allowed and before.get(key) != after.get(key)
    ]
    if changed:
        raise ConfigError(
            f"resume refused, the checkpoint in {str(path.parent)!r} differs: {'; '.join(changed)} "
            "(only the budget, evaluation and logging fields may change; or use another "
            "experiment.output_dir)"
        )


def _leaves(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out = {}
    for key, value in config.items():
        if isinstance(value, dict):
            out.update(_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _message_values(batch):
    keys = [k for k in batch.keys(True, True) if isinstance(k, tuple) and k[-1] == "message_sent"]
    return batch.get(keys[0]) if keys else None


class Experiment:
    """A run: its config, envs, algorithm, counters and run directory.

    ``eval_episodes`` sizes the evaluation env (default: ``experiment.eval_episodes``).
    """

    def __init__(
        self,
        config: RunConfig | Mapping[str, Any],
        run_dir: str | Path | None = None,
        eval_episodes: int | None = None,
    ):
        self.config = config if isinstance(config, RunConfig) else build_run_config(config)
        run, exp = self.config, self.config.experiment
        self.run_dir = Path(run_dir or exp.output_dir or ".")
        check_resources(self.config, eval_episodes)
        torch.manual_seed(run.seed)  # network initialisation
        self.env = self.make_env(exp.num_envs, run.seed)
        self.eval_env = self.make_env(
            eval_episodes or exp.eval_episodes, exp.eval_seed + run.seed, compile_kernels=False
        )
        self.algo: Algorithm = make_algo(run.algo, self.env, exp.frames, run.device)
        if exp.init_from is not None:
            self._init_weights(exp.init_from)
        self.counters = {"frames": 0, "iterations": 0, "last_eval": 0, "last_checkpoint": 0}
        self._resume_rng: dict | None = None
        self._buffer_meta: dict | None = None  # the replay buffer's record at the last save

    def _init_weights(self, source: str) -> None:
        """The networks of ``experiment.init_from`` (a run dir, model or checkpoint)."""
        if not hasattr(self.algo, "load_weights"):
            raise ConfigError(
                f"experiment.init_from with algo.name={self.config.algo.name!r}: allowed with "
                "maddpg or iddpg"
            )
        try:
            path = find_model(source)
        except ConfigError as err:
            raise ConfigError(f"experiment.init_from: {err}") from None
        self.algo.load_weights(load_checkpoint(path)["algo"])

    @classmethod
    def from_overrides(
        cls, overrides: Sequence[str], run_dir: str | Path | None = None
    ) -> Experiment:
        """Compose ``conf/`` with command-line style overrides (``+scenario=…``, ``seed=1``)."""
        return cls(compose_run(overrides), run_dir)

    def make_env(self, num_envs: int, seed: int, compile_kernels: bool | None = None):
        """An env of this run's scenario and channel (evaluation envs: ``compile_kernels=False``,
        a compile per batch shape costs more than their few steps)."""
        run = self.config
        return make_env(
            run.scenario,
            run.channel,
            num_envs=num_envs,
            device=run.device,
            seed=seed,
            compile_kernels=compile_kernels,
        )

    # ---- state --------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The training state: config, algorithm, RNG states, counters (not the replay buffer,
        which :meth:`save` writes beside it)."""
        return {
            "config": self.config.to_dict(),
            "algo": self.algo.state_dict(),
            "buffer": None,
            "rng": self._rng_state(),
            "counters": dict(self.counters),
            "frames": self.counters["frames"],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Resume from a checkpoint (the RNG states apply at the next batch's reset); its replay
        buffer, if it has one, is read from the run directory."""
        self.algo.load_state_dict(state["algo"])
        if state.get("buffer") is not None:
            load_buffer(self.run_dir, self.algo.buffer, state["buffer"])
            self._buffer_meta = state["buffer"]
        elif self.algo.buffer is not None and state["counters"]["frames"] > 0:
            print(
                "warning: the checkpoint has no replay buffer (experiment.save_buffer=false): "
                "training goes on with an empty one, so this is not an exact resume",
                file=sys.stderr,
            )
        self.counters = dict(state["counters"])
        self._resume_rng = state.get("rng")

    def save(self) -> Path:
        """Checkpoint: the replay buffer's filled part (``experiment.save_buffer``), then the
        training state, then older buffers and checkpoints beyond ``keep_checkpoints`` go."""
        exp, frames = self.config.experiment, self.counters["frames"]
        meta = None
        if exp.save_buffer and self.algo.buffer is not None:
            meta = save_buffer(self.run_dir, self.algo.buffer, self._buffer_meta)
        path = self.run_dir / CHECKPOINT_NAME
        save_checkpoint(path, {**self.state_dict(), "buffer": meta})
        prune_buffers(self.run_dir, meta)
        self._buffer_meta = meta
        if exp.keep_checkpoints > 1:
            shutil.copyfile(path, self.run_dir / f"checkpoint-{frames}.pt")
            old = sorted(
                self.run_dir.glob("checkpoint-*.pt"), key=lambda p: int(p.stem.split("-")[1])
            )
            for stale in old[: -(exp.keep_checkpoints - 1)]:
                stale.unlink()
        return path

    def _rng_state(self) -> dict[str, Any]:
        """torch's global RNG, the env's ``base_env.rng`` (its ``get_state``), the transforms'."""
        rng = getattr(self.env.base_env, "rng", None)
        return {
            "torch": torch.get_rng_state(),
            "env": rng.get_state() if rng is not None else None,
            "transforms": self.env.transform.state_dict(),
        }

    def _set_rng_state(self, state: dict[str, Any]) -> None:
        torch.set_rng_state(state["torch"])
        rng = getattr(self.env.base_env, "rng", None)
        if rng is not None and state.get("env") is not None:
            rng.set_state(state["env"])
        self.env.transform.load_state_dict(state["transforms"])

    # ---- evaluation ---------------------------------------------------------------------------
    def evaluate(self, episodes: int | None = None, seed: int | None = None) -> dict[str, Any]:
        """Score the deterministic policy on ``episodes`` held-out episodes (default: the final
        evaluation's, seeded ``eval_seed + seed + 1``)."""
        run, exp = self.config, self.config.experiment
        seed = exp.eval_seed + run.seed + 1 if seed is None else seed
        env = self.make_env(episodes or exp.final_eval_episodes, seed, compile_kernels=False)
        summary, _, _ = evaluate_policy(env, self.algo.policy, seed)
        return summary

    # ---- training -----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Train (or resume) in the run directory, then evaluate; return the final summary."""
        run, exp = self.config, self.config.experiment
        torch.set_num_threads(exp.threads or default_threads())
        ckpt_path = self.run_dir / CHECKPOINT_NAME
        if ckpt_path.exists():  # refused before anything is written
            check_resumable(load_checkpoint(ckpt_path)["config"], run, ckpt_path)
        check_output_dir("experiment.output_dir", self.run_dir)
        with RunLock(self.run_dir):
            resume = load_checkpoint(ckpt_path) if ckpt_path.exists() else None
            config_yaml = yaml.safe_dump(run.to_dict(), sort_keys=False)
            (self.run_dir / "config.yaml").write_text(config_yaml)
            if resume is not None:
                self.load_state_dict(resume)
            logger = RunLogger(self.run_dir, exp.loggers, run.to_dict(), text_log="train.log")
            try:
                summary: dict[str, Any] = {}
                if self.algo.trainable and not self._finished():
                    self._loop(logger)
                if self._finished() or not self.algo.trainable:
                    summary = self._final(logger)
            finally:
                logger.close()
        return summary

    def _finished(self) -> bool:
        """Whether training is over: the budget spent, or ``experiment.stop_at_success``
        reached (``counters["stopped_at_success"]``, kept in the checkpoint)."""
        return (
            self.counters["frames"] >= self.config.experiment.frames
            or "stopped_at_success" in self.counters
        )

    def _final(self, logger: RunLogger) -> dict[str, Any]:
        run, exp = self.config, self.config.experiment
        seed = exp.eval_seed + run.seed + 1
        final_env = self.make_env(exp.final_eval_episodes, seed, compile_kernels=False)
        summary, _, rollout = evaluate_policy(final_env, self.algo.policy, seed)
        meta = {"scenario": run.scenario_name, "algo": run.algo.name}
        summary.update(frames=self.counters["frames"], **meta)
        logger.scalars(summary, self.counters["frames"], prefix="final")
        (self.run_dir / "eval.json").write_text(json.dumps(summary, indent=2))
        LOG.info("final evaluation: %s", json.dumps(summary))
        if exp.keep_best and (self.run_dir / BEST_NAME).is_file():
            self.algo.load_state_dict(load_checkpoint(self.run_dir / BEST_NAME)["algo"])
            best, _, _ = evaluate_policy(final_env, self.algo.policy, seed)
            best.update(
                frames=self.counters["best_frames"],
                selection_success_rate=self.counters["best_success"],
                selection_episodes=exp.eval_episodes,
                **meta,
            )
            (self.run_dir / "eval_best.json").write_text(json.dumps(best, indent=2))
        if exp.log_animation:  # the first final-evaluation episode, as a GIF and in TensorBoard
            animate_episode(
                rollout[0], run.scenario_name, self.run_dir / "final_episode.gif", **self._extras()
            )
            figure = plot_episode(rollout[0], run.scenario_name, **self._extras())
            logger.figure("final/episode", figure, self.counters["frames"])
        return summary

    def _extras(self) -> dict[str, Any]:
        """What the drawing needs beyond the rollout: the hull."""
        return {"params": getattr(self.env.base_env, "params", "usv7")}

    def _policy_payload(self, frames: int) -> dict[str, Any]:
        """A checkpoint of the current policy alone (no replay buffer): what ``evaluate`` loads."""
        return {
            "config": self.config.to_dict(),
            "algo": self.algo.state_dict(),
            "buffer": None,
            "frames": frames,
        }

    def _loop(self, logger: RunLogger) -> None:
        run, exp, env, counters = self.config, self.config.experiment, self.env, self.counters
        frames_per_batch = exp.num_envs * env.base_env.max_steps
        remaining = exp.frames - counters["frames"]
        restore = [self._resume_rng] if self._resume_rng is not None else []

        def pre_collect():  # restores the RNG states right before the first batch's reset
            if restore:
                self._set_rng_state(restore.pop())

        collector = Collector(
            env,
            self.algo.explore_policy,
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
                logs = self.algo.update(batch)
                counters["frames"] += batch.numel()
                counters["iterations"] += 1
                step = counters["frames"]
                now = time.perf_counter()
                train = self._batch_stats(batch)
                logger.scalars(logs, step, prefix="loss")
                logger.scalars(train, step, prefix="train")
                logger.scalars(
                    {"frames_per_s": (step - f_last) / max(now - t_last, 1e-9)}, step, "perf"
                )
                t_last, f_last = now, step
                message = _message_values(batch)
                if message is not None:
                    logger.scalars(
                        {"norm_mean": float(message.norm(dim=-1).mean())}, step, "messages"
                    )
                    logger.histogram("messages/values", message.flatten(), step)
                if step - counters["last_eval"] >= exp.eval_interval or step >= exp.frames:
                    counters["last_eval"] = step
                    summary, _, _ = evaluate_policy(
                        self.eval_env, self.algo.policy, exp.eval_seed + run.seed
                    )
                    logger.scalars(summary, step, prefix="eval")
                    LOG.info(
                        "frames %d/%d: train return %.2f, eval success %.3f",
                        step,
                        exp.frames,
                        train.get("episode_return", float("nan")),
                        summary["success_rate"],
                    )
                    if exp.keep_best and summary["success_rate"] > counters.get(
                        "best_success", -1.0
                    ):
                        counters.update(best_success=summary["success_rate"], best_frames=step)
                        save_checkpoint(self.run_dir / BEST_NAME, self._policy_payload(step))
                    level = exp.stop_at_success
                    if level is not None and summary["success_rate"] >= level:
                        counters["stopped_at_success"] = summary["success_rate"]
                        LOG.info("eval success reached %.3f at frames %d: stopping", level, step)
                bar.update(batch.numel())
                bar.set_postfix(
                    ret=f"{train.get('episode_return', float('nan')):.1f}",
                    success=f"{summary.get('success_rate', float('nan')):.2f}",
                )
                finished = self._finished()
                if (
                    finished
                    or stop.requested
                    or step - counters["last_checkpoint"] >= exp.checkpoint_interval
                ):
                    counters["last_checkpoint"] = step
                    self.save()
                if finished or stop.requested:
                    break
        collector.shutdown()
        bar.close()
        if stop.requested:
            raise RunInterrupted(stop.signal, counters["frames"], exp.frames, self.run_dir)

    def _batch_stats(self, batch) -> dict[str, Any]:
        """Training-episode statistics of the episodes that ended in ``batch``: the scenario's
        metrics, the team return and the return of each group."""
        done = batch.get(("next", "done"))[..., 0]
        if not bool(done.any()):
            return {}
        returns = group_returns(batch)
        team = returns.get("ships", next(iter(returns.values())))
        per_episode = self.env.base_env.episode_metrics(batch)
        ended = done.any(-1)
        out = {"episode_return": team, "group_return": returns}
        for key in ("success", "collision", "final_distance"):
            if key in per_episode:
                out[f"{key}_rate" if key != "final_distance" else key] = float(
                    per_episode[key][ended].float().mean()
                )
        return out


def train(config: RunConfig | Mapping[str, Any], run_dir: str | Path) -> dict[str, Any]:
    """Train (or resume) the run of ``config`` in ``run_dir``; return the final evaluation."""
    return Experiment(config, run_dir).run()
