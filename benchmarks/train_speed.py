"""Wall-clock time for MADDPG to reach evaluation-success thresholds.

Each case is one training on the scenario's defaults (``train()``, the code path of
``python -m marine_rl.train``) with an evaluation every ``--eval-interval`` frames on 200 held-out
episodes. The time to a threshold is the wall clock from the start of ``train()`` to the first
evaluation at or above it, evaluations and checkpoints included. Also reported: frames and
episodes used by then (beside the paper's budget), frames/s and gradient updates/s over the run,
and the final 1000-episode evaluation. Rows of scenarios not in ``--cases`` are kept from the
existing results file.

    python benchmarks/train_speed.py                      # both scenarios, seed 0
    python benchmarks/train_speed.py --cases collision --device cuda
    python benchmarks/train_speed.py --baseline ../baseline  # also an older checkout, same run

``--baseline DIR`` trains every case a second time with the code of another checkout (a git
worktree of an earlier commit), in a subprocess whose ``PYTHONPATH`` starts with ``DIR``, right
after the current code's run of the same case: both on their own defaults (threads included).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch
import yaml
from _harness import (
    add_run_args,
    benchmark_parser,
    cpu_model,
    cpu_vector_flags,
    md_table,
    name_list,
    parse_checked,
    write_results,
)
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from marine_rl.experiment import train

#: thresholds on evaluation success, and the paper's training budget in episodes
CASES = {
    "navigation": {"thresholds": (0.84, 0.95), "paper_episodes": 2500},
    "collision": {"thresholds": (0.79, 0.95), "paper_episodes": 5000},
}


def run_case(
    scenario: str, seed: int, device: str, eval_interval: int, out: Path, frames: int | None
) -> dict:
    raw = {
        "seed": seed,
        "device": device,
        "scenario": {"name": scenario},
        "algo": {"name": "maddpg"},
        "channel": None,
        "experiment": {
            "frames": frames,
            "eval_interval": eval_interval,
            "checkpoint_interval": 10**9,
            "progress": False,
            "output_dir": str(out),
        },
    }
    start = time.time()
    final = train(raw, out)
    wall = time.time() - start
    events = EventAccumulator(str(out / "tb"), size_guidance={"scalars": 0})
    events.Reload()
    curve = [(e.step, e.value, e.wall_time - start) for e in events.Scalars("eval/success_rate")]
    run_cfg = yaml.safe_load((out / "config.yaml").read_text())  # the resolved run config
    max_steps = run_cfg["scenario"]["max_steps"]
    num_envs = run_cfg["experiment"]["num_envs"]
    frames = final["frames"]
    per_batch = run_cfg["algo"]["updates_per_batch"]  # resolved: the scenario's default
    updates = frames // (num_envs * max_steps) * per_batch
    result = {
        "scenario": scenario,
        "seed": seed,
        "device": device,
        "num_envs": num_envs,
        "frames": frames,
        "wall_s": wall,
        "frames_per_s": frames / wall,
        "updates_per_s": updates / wall,
        "updates": updates,
        "paper_budget_episodes": CASES[scenario]["paper_episodes"],
        "final_eval": {k: final[k] for k in ("episodes", "success_rate", "success_ci95")},
        "curve": [{"frames": f, "success_rate": s, "wall_s": t} for f, s, t in curve],
        "thresholds": {},
    }
    for level in CASES[scenario]["thresholds"]:
        hit = next(((f, t) for f, s, t in curve if s >= level), None)
        result["thresholds"][f"{level:.2f}"] = (
            None
            if hit is None
            else {"wall_s": hit[1], "frames": hit[0], "episodes": hit[0] // max_steps}
        )
    return result


def run_baseline(checkout: Path, scenario: str, args) -> dict:
    """:func:`run_case` with the code of ``checkout``, in a subprocess."""
    env = {**os.environ, "PYTHONPATH": f"{checkout}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    cmd = [sys.executable, __file__, "--worker", scenario, "--seed", str(args.seed)]
    cmd += ["--device", args.device, "--eval-interval", str(args.eval_interval)]
    cmd += [] if args.frames is None else ["--frames", str(args.frames)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _worker(argv: list[str]) -> int:
    """``--worker SCENARIO ...``: one case with whatever ``marine_rl`` imports, JSON on stdout."""
    import marine_rl

    parser = benchmark_parser("train_speed.py --worker", "one case")
    parser.add_argument("--worker", required=True)
    add_run_args(parser)
    parser.add_argument("--eval-interval", type=int, default=25_600)
    parser.add_argument("--frames", type=int, default=None)
    args, _ = parse_checked(parser, argv)
    with tempfile.TemporaryDirectory() as tmp:
        row = run_case(
            args.worker, args.seed, args.device, args.eval_interval, Path(tmp), args.frames
        )
    row["code"] = str(Path(marine_rl.__file__).resolve().parent.parent)
    print(json.dumps(row), flush=True)
    return 0


def _markdown(rows: list[dict]) -> str:
    """One line per scenario and threshold: time, frames and episodes to it, rates, final eval."""
    columns = (
        "scenario",
        "code",
        "device",
        "threshold",
        "wall [min]",
        "frames",
        "episodes (paper budget)",
        "frames/s",
        "updates/s",
        "final success (1000 ep.)",
    )
    cells = []
    for r in rows:
        final = r["final_eval"]
        for level, hit in r["thresholds"].items():
            wall, frames, episodes = (
                (f"{hit['wall_s'] / 60:.1f}", hit["frames"], hit["episodes"])
                if hit
                else (f"not reached in {r['wall_s'] / 60:.1f}", f"> {r['frames']}", "—")
            )
            cells.append(
                (
                    r["scenario"],
                    r.get("label", "current"),
                    r["device"],
                    f"{float(level):.0%}",
                    wall,
                    frames,
                    f"{episodes} ({r['paper_budget_episodes']})",
                    f"{r['frames_per_s']:.0f}",
                    f"{r['updates_per_s']:.1f}",
                    f"{final['success_rate']:.1%} "
                    f"[{final['success_ci95'][0]:.1%}, {final['success_ci95'][1]:.1%}]",
                )
            )
    lines = [
        "# Training speed: MADDPG to evaluation-success thresholds",
        "",
        "`python benchmarks/train_speed.py`; wall clock from the start of training, evaluations "
        "(200 episodes each) included. Episodes = frames / max_steps.",
        "",
        *md_table(columns, "l" * len(columns), cells),
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = benchmark_parser("train_speed.py", __doc__.splitlines()[0])
    parser.add_argument(
        "--cases",
        type=name_list(CASES),
        default=",".join(CASES),
        help=f"comma-separated scenarios (default {','.join(CASES)})",
    )
    add_run_args(parser)
    parser.add_argument("--eval-interval", type=int, default=25_600)
    parser.add_argument("--frames", type=int, default=None, help="default: the scenario's")
    parser.add_argument(
        "--baseline", type=Path, default=None, help="also time the code of this checkout"
    )
    args, _ = parse_checked(parser, argv)  # all checked before anything trains
    if args.baseline is not None and not (args.baseline / "marine_rl" / "__init__.py").is_file():
        parser.exit(2, f"error: --baseline={str(args.baseline)!r} is not a marine_rl checkout\n")
    rows = []
    for scenario in args.cases:
        with tempfile.TemporaryDirectory() as tmp:
            rows.append(
                run_case(
                    scenario, args.seed, args.device, args.eval_interval, Path(tmp), args.frames
                )
            )
        print(json.dumps(rows[-1]["thresholds"]), flush=True)
        if args.baseline is not None:
            rows.append(run_baseline(args.baseline.resolve(), scenario, args))
            rows[-1]["label"] = f"baseline ({args.baseline.name})"
            ratio = rows[-2]["updates_per_s"] / rows[-1]["updates_per_s"]
            rows[-2]["updates_per_s_vs_baseline"] = ratio
            print(json.dumps(rows[-1]["thresholds"]), f"updates/s ratio {ratio:.2f}", flush=True)
    meta = {
        "machine": platform.platform(),
        "processor": platform.processor(),
        "cpu_model": cpu_model(),
        "cpu_vector_flags": cpu_vector_flags(),
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),  # as train() set them (experiment.threads)
    }
    name = "train_speed" if args.device == "cpu" else f"train_speed_{args.device}"
    path = args.out / f"{name}.json"
    if path.is_file():  # keep the other scenarios' rows of an earlier run
        earlier = json.loads(path.read_text())["runs"]
        rows = [r for r in earlier if r["scenario"] not in args.cases] + rows
        rows.sort(key=lambda r: list(CASES).index(r["scenario"]))
    write_results(args.out, name, {"meta": meta, "runs": rows}, _markdown(rows))
    print(_markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(_worker(sys.argv[1:]) if "--worker" in sys.argv else main())
