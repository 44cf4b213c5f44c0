"""Train one configuration over several seeds and collect the results (RESULTS.md).

    python experiments/seeds.py X6 --scenario collision --algos maddpg,iddpg,mappo --seeds 0-4
    python experiments/seeds.py X1 --scenario navigation --algos maddpg --channel blocked

Each (algo, seed) is one ``python -m marine_rl.train`` run on the defaults (plus ``--set``
overrides) in ``runs/<experiment>/<algo>[_<channel>]_s<seed>``; a run that already has its
``eval.json`` is not trained again, and an interrupted one resumes from its checkpoint. ``--jobs``
runs that many at once, each with its share of the cores as torch threads
(``experiment.threads``, unless ``--set`` gives it). ``{seed}`` in a ``--set`` value stands for
the run's seed (a chain of runs: ``experiment.init_from=runs/F5/maddpg_fleet_n2_s{seed}``).
The collected file ``experiments/results/<experiment>.json`` holds per run the final
1000-episode evaluation, the 200-episode evaluation curve from TensorBoard and, with
``experiment.keep_best=true``, the best-evaluated policy's score on the final episodes;
``experiments/make_results.py`` summarises it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from marine_rl.config.run import default_threads

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def curve(run_dir: Path, tag: str = "eval/success_rate") -> tuple[list[list[float]], list[float]]:
    """``[[frames, value], ...]`` of one TensorBoard scalar of a run, and the wall clock [s] at
    each point, counted from the run's first logged scalar."""
    events = EventAccumulator(str(run_dir / "tb"), size_guidance={"scalars": 0})
    events.Reload()
    tags = events.Tags()["scalars"]
    if tag not in tags:
        return [], []
    start = min(events.Scalars(t)[0].wall_time for t in tags)
    points = events.Scalars(tag)
    return [[e.step, e.value] for e in points], [round(e.wall_time - start, 1) for e in points]


def train_one(run_dir: Path, overrides: list[str], log: Path) -> int:
    """Train (or resume) one run in a subprocess; return its exit status."""
    if (run_dir / "eval.json").is_file():
        return 0
    run_dir.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "marine_rl.train", *overrides]
    cmd += [f"experiment.output_dir={run_dir}", "experiment.progress=false"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with open(log, "w") as out:
        return subprocess.call(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=ROOT, env=env)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiment", help="name, e.g. X6")
    parser.add_argument("--scenario", required=True)
    parser.add_argument("--algos", default="maddpg")
    parser.add_argument("--seeds", default="0-4", help="e.g. 0-4 or 0,2,5")
    parser.add_argument("--channel", default=None)
    parser.add_argument("--set", nargs="*", default=[], help="extra key=value overrides")
    parser.add_argument("--tag", default=None, help="run-name suffix for --set variants")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--runs", type=Path, default=ROOT / "runs")
    args = parser.parse_args(argv)

    jobs = []
    for algo in args.algos.split(","):
        name = "_".join(x for x in (algo, args.channel, args.tag) if x)
        for seed in _seeds(args.seeds):
            overrides = [f"+scenario={args.scenario}", f"+algo={algo}", f"seed={seed}"]
            overrides += [f"+channel={args.channel}"] if args.channel else []
            overrides += [o.replace("{seed}", str(seed)) for o in args.set]
            if not any(o.startswith("experiment.threads=") for o in args.set):
                overrides.append(f"experiment.threads={default_threads(args.jobs)}")
            run_dir = args.runs / args.experiment / f"{name}_s{seed}"
            jobs.append((name, algo, seed, run_dir, overrides))
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        codes = list(
            pool.map(lambda j: train_one(j[3], j[4], j[3].parent / f"{j[3].name}.log"), jobs)
        )
    failed = [str(j[3]) for j, c in zip(jobs, codes, strict=True) if c != 0]
    if failed:
        print(f"error: {len(failed)} run(s) failed, see their .log: {', '.join(failed)}")
        return 1

    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / f"{args.experiment}.json"
    collected = json.loads(out.read_text()) if out.is_file() else {"runs": []}
    fresh = {(name, seed) for name, _, seed, _, _ in jobs}
    collected["runs"] = [r for r in collected["runs"] if (r["name"], r["seed"]) not in fresh]
    for name, algo, seed, run_dir, overrides in jobs:
        points, seconds = curve(run_dir)
        collected["runs"].append(
            {
                "name": name,
                "algo": algo,
                "seed": seed,
                "scenario": args.scenario,
                "channel": args.channel,
                "overrides": overrides,
                "final": json.loads((run_dir / "eval.json").read_text()),
                "curve": points,
                "curve_seconds": seconds,
            }
        )
        if (run_dir / "eval_best.json").is_file():  # experiment.keep_best=true
            collected["runs"][-1]["best"] = json.loads((run_dir / "eval_best.json").read_text())
    collected["runs"].sort(key=lambda r: (r["name"], r["seed"]))
    out.write_text(json.dumps(collected, indent=1) + "\n")
    print(f"{out}: {len(collected['runs'])} runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
