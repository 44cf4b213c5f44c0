"""Checkpoint size and save time, before (the whole replay buffer inside the file) and after
(a small training state, the buffer's filled part beside it), for the default runs.

    python benchmarks/checkpoint_io.py [--fills 1280,51200,204800] [--out DIR]

Per case (navigation; collision with 2, 4 and 6 ships, each on its defaults) the replay buffer is
filled to each of ``--fills`` frames with collected transitions, then saved both ways:

- before: the earlier format — one ``torch.save`` of the training state and the buffer rows as
  a slice of the preallocated ``buffer_size``-row storage (a slice saves its whole storage);
- after: ``Experiment.save()`` — ``checkpoint.pt`` plus ``buffer/`` (the filled rows in memmap
  chunks, storage allocated for at most the run's frames; a save writes only the chunks changed
  since the previous one, so the "after" time of each fill is that of its new rows).

The share of a run's wall clock spent saving is the time of one checkpoint's save (after the
largest fill, ``checkpoint_interval`` more rows) times the run's checkpoints, divided by the
default run's wall clock as measured by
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


def add_rows(experiment: Experiment, count: int) -> None:
    """Write ``count`` collected transitions into the experiment's buffer (one batch, repeated;
    past its capacity the buffer wraps, as in training)."""
    algo, env = experiment.algo, experiment.env
    batch = env.rollout(env.base_env.max_steps, algo.explore_policy, break_when_any_done=False)
    rows = batch.select(*algo.keys).reshape(-1)
    while count > 0:
        algo.buffer.extend(rows[: min(count, rows.shape[0])])
        count -= min(count, rows.shape[0])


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
            add_rows(experiment, frames - len(experiment.algo.buffer))
            experiment.counters["frames"] = frames
            before_path = Path(tmp) / "before.pt"
            t_before = timed(lambda p=before_path: save_before(experiment, p))
            t_after = timed(experiment.save)
            buffer_dir = experiment.run_dir / "buffer"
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
        exp = experiment.config.experiment
        add_rows(experiment, exp.checkpoint_interval)  # what a checkpoint of the run adds
        experiment.counters["frames"] += exp.checkpoint_interval
        interval_save = timed(experiment.save)
        shutil.rmtree(experiment.run_dir)
    checkpoints = exp.frames // exp.checkpoint_interval + 1  # the last one at the end
    total_save = checkpoints * interval_save
    wall = run_seconds(scenario)
    return {
        "scenario": scenario,
        "n_ships": experiment.env.base_env.n_ships,
        "frames": exp.frames,
        "checkpoints": checkpoints,
        "interval_save_s": interval_save,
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
