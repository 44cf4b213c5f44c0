"""Checkpoint size and save time, before (the whole replay buffer inside the file) and after
(a small training state, the buffer's filled part beside it), for the default runs.

    python benchmarks/checkpoint_io.py [--fills 1280,51200,204800] [--out DIR]

Per case (navigation; collision with 2, 4 and 6 ships, each on its defaults) the replay buffer is
filled to each of ``--fills`` frames with collected transitions, then saved both ways:

- before: the earlier format — one ``torch.save`` of the training state and the buffer rows as
  a slice of the preallocated ``buffer_size``-row storage (a slice saves its whole storage);
- after: ``Experiment.save()`` — ``checkpoint.pt`` plus ``buffer-<frames>/`` (a memmap of the
  filled rows, storage allocated for at most the run's frames).

The share of a run's wall clock spent saving is the sum of the after-save times over the run's
checkpoint schedule (every ``checkpoint_interval`` frames; a straight line fitted to the measured
times against the rows stored) divided by the default run's wall clock as measured by
``train_speed.py`` (``results/train_speed.json``; the two-ship collision run's for N = 4 and 6,
which take longer, so their share is overstated).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from _harness import (
    RESULTS_DIR,
    add_run_args,
    benchmark_parser,
    int_list,
    machine_info,
    md_table,
    parse_checked,
    write_results,
)
from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer

from marine_rl.experiment import Experiment

CASES = [("navigation", None), ("collision", 2), ("collision", 4), ("collision", 6)]


def folder_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def fill(experiment: Experiment, frames: int) -> None:
    """Put ``frames`` collected transitions in the experiment's buffer (one batch, repeated)."""
    algo, env = experiment.algo, experiment.env
    batch = env.rollout(env.base_env.max_steps, algo.explore_policy, break_when_any_done=False)
    rows = batch.select(*algo.keys).reshape(-1)
    while len(algo.buffer) < frames:
        algo.buffer.extend(rows[: frames - len(algo.buffer)])


def timed(call) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def save_before(experiment: Experiment, path: Path) -> None:
    """The earlier checkpoint: the buffer rows as a slice of a ``buffer_size``-row storage."""
    old = TensorDictReplayBuffer(
        storage=LazyTensorStorage(experiment.config.algo.buffer_size), sampler=RandomSampler()
    )
    data = experiment.algo.buffer.storage[: len(experiment.algo.buffer)]
    old.extend(data)
    payload = {**experiment.state_dict()}
    payload["buffer"] = {"size": len(old), "data": old.storage[: len(old)].to_dict()}
    with open(path, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())


def run_seconds(scenario: str) -> float:
    """Wall clock [s] of the scenario's default training run (``train_speed.py``)."""
    runs = json.loads((RESULTS_DIR / "train_speed.json").read_text())["runs"]
    return next(r["wall_s"] for r in runs if r["scenario"] == scenario)


def run_case(scenario: str, n_ships: int | None, fills: list[int]) -> dict:
    raw = {"scenario": {"name": scenario}, "algo": {"name": "maddpg"}}
    if n_ships is not None:
        raw["scenario"]["n_ships"] = n_ships
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        experiment = Experiment(raw, Path(tmp) / "run")
        experiment.run_dir.mkdir()
        capacity = experiment.algo.buffer.storage.max_size  # the run's frames at most
        for frames in sorted({min(f, capacity) for f in fills}):
            fill(experiment, frames)
            experiment.counters["frames"] = frames
            before_path = Path(tmp) / "before.pt"
            t_before = timed(lambda p=before_path: save_before(experiment, p))
            t_after = timed(experiment.save)
            buffer_dir = next(experiment.run_dir.glob("buffer-*"))
            rows.append(
                {
                    "frames_stored": frames,
                    "before_mb": before_path.stat().st_size / 1e6,
                    "before_s": t_before,
                    "state_mb": (experiment.run_dir / "checkpoint.pt").stat().st_size / 1e6,
                    "buffer_mb": folder_bytes(buffer_dir) / 1e6,
                    "after_s": t_after,
                }
            )
            before_path.unlink()
        shutil.rmtree(experiment.run_dir)
    exp = experiment.config.experiment
    schedule = np.arange(exp.checkpoint_interval, exp.frames + 1, exp.checkpoint_interval)
    stored = np.minimum(schedule, experiment.config.algo.buffer_size)
    xs, ys = [r["frames_stored"] for r in rows], [r["after_s"] for r in rows]
    slope, intercept = np.polyfit(xs, ys, 1) if len(xs) > 1 else (0.0, ys[0])
    total_save = float(np.clip(intercept + slope * stored, 0.0, None).sum())
    wall = run_seconds(scenario)
    return {
        "scenario": scenario,
        "n_ships": experiment.env.base_env.n_ships,
        "frames": exp.frames,
        "checkpoints": len(schedule),
        "rows": rows,
        "save_s_per_run": total_save,
        "run_wall_s": wall,
        "save_share_of_run": total_save / wall,
    }


def main(argv: list[str] | None = None) -> None:
    parser = benchmark_parser("checkpoint_io.py", __doc__.splitlines()[0])
    add_run_args(parser)
    parser.add_argument("--fills", type=int_list, default=[1280, 51200, 204800, 600000])
    args, device = parse_checked(parser, argv)
    torch.set_num_threads(1)
    cases = [run_case(s, n, sorted(args.fills)) for s, n in CASES]
    data = {"machine": machine_info(device, "float32"), "cases": cases}
    body = []
    for c in cases:
        for r in c["rows"]:
            body.append(
                [
                    f"{c['scenario']} N={c['n_ships']}",
                    f"{r['frames_stored']:,}",
                    f"{r['before_mb']:.1f}",
                    f"{r['before_s']:.2f}",
                    f"{r['state_mb']:.2f}",
                    f"{r['buffer_mb']:.1f}",
                    f"{r['after_s']:.2f}",
                ]
            )
    share = [
        [f"{c['scenario']} N={c['n_ships']}", c["checkpoints"], f"{c['save_s_per_run']:.1f}"]
        for c in cases
    ]
    for row, c in zip(share, cases, strict=True):
        row += [f"{c['run_wall_s']:.0f}", f"{100 * c['save_share_of_run']:.2f}%"]
    cols = ["run", "frames stored", "before [MB]", "before [s]", "state [MB]", "buffer [MB]"]
    text = [
        "# Checkpoint size and save time",
        "",
        *md_table([*cols, "after [s]"], "lrrrrrr", body),
        "",
        "Saving over a default run (its checkpoint schedule):",
        "",
        *md_table(["run", "checkpoints", "save [s]", "run [s]", "share"], "lrrrr", share),
        "",
    ]
    write_results(args.out, "checkpoint_io", data, "\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
