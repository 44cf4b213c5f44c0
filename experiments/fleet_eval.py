"""Collect the fleet evaluations of RESULTS.md's F2, F3 and F4 rows.

    python experiments/fleet_eval.py sizes <policy> [<policy> ...] --sizes 2,3,4,6,8,10
                                     [--episodes 1000] [--label NAME] [--trained TEXT]
                                     [--set scenario.<field>=<value> ...]
    python experiments/fleet_eval.py imazu <policy> [<policy> ...] [--modes file,hold]
                                     [--file imazu]
    python experiments/fleet_eval.py safety <policy> [<policy> ...] --sizes 2,4,8
                                     [--episodes 2000] [--file imazu] [--modes file,hold]

``sizes``: ``python -m marine_rl.evaluate <policy> scenario.n_ships=N`` for every N and every
policy given (the seeds of one recipe), into the entry ``--label`` of
``experiments/results/F3.json`` (its other policies and the other entries kept); ``--set``
adds overrides to every evaluation (e.g. a policy trained on a widened sampler scored on the
default one), recorded in the entry as ``overrides``.
``imazu``: ``python -m marine_rl.evaluate <policy> scenario.file=<file>
scenario.file_targets=<mode>`` per policy and mode, into
``experiments/results/F2.json`` (other entries kept), and the first policy's per-case figure of
the first mode as ``figures/F2_<file>.png``. ``safety``: each policy at each size (those it can
play) and, with ``--file``, on the file in each mode, without and with the runtime safety filter
(``safety=rudder``, :mod:`marine_rl.maritime.safety`), into ``experiments/results/F4.json``
(other entries kept).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def evaluate(policy: str, *options: str, figure: str | None = None) -> dict:
    """The JSON that ``python -m marine_rl.evaluate`` prints last; ``figure``: where to copy
    the per-case figure it drew (``render=true``)."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "marine_rl.evaluate", policy, *options, f"output_dir={out}"]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:  # the evaluator's one-line message (a bad override, …)
            lines = (done.stderr or done.stdout).strip().splitlines() or ["no output"]
            sys.exit(f"{' '.join(cmd[2:4])} failed: {lines[-1]}")
        drawn = next(Path(out).glob("cases_*.png"), None)
        if drawn is not None and figure is not None:
            shutil.copy(drawn, RESULTS / "figures" / figure)
    return json.loads(done.stdout.strip().splitlines()[-1])


def sizes(args) -> None:
    path = RESULTS / "F3.json"
    data = json.loads(path.read_text()) if path.is_file() else {"entries": []}
    label = args.label or args.policies[0]
    runs = []
    for policy in args.policies:  # the seeds of one recipe
        by_size = {}
        for n in (int(s) for s in args.sizes.split(",")):
            options = (f"scenario.n_ships={n}", f"episodes={args.episodes}", *args.set)
            summary = evaluate(policy, *options)
            by_size[str(n)] = summary
            print(
                f"{policy} N = {n}: success {summary['success_rate']:.3f}, collisions "
                f"{summary['collision_rate']:.3f}"
            )
        runs.append({"policy": policy, "by_size": by_size})
    old = next((e for e in data["entries"] if e["label"] == label), {"runs": []})
    fresh = {r["policy"] for r in runs}
    kept = [r for r in old["runs"] if r["policy"] not in fresh]
    entry = {"label": label, "trained": args.trained, "runs": kept + runs}
    if args.set:
        entry["overrides"] = args.set
    data["entries"] = [e for e in data["entries"] if e["label"] != label] + [entry]
    path.write_text(json.dumps(data, indent=1) + "\n")


def imazu(args) -> None:
    path = RESULTS / "F2.json"
    data = json.loads(path.read_text()) if path.is_file() else {"evaluations": []}
    fresh = [(p, m, args.file) for p in args.policies for m in args.modes.split(",")]
    data["evaluations"] = [
        e for e in data["evaluations"] if (e["policy"], e["mode"], e["file"]) not in fresh
    ]
    for k, (policy, mode, file) in enumerate(fresh):
        options = [f"scenario.file={file}", f"scenario.file_targets={mode}"]
        if k == 0:
            summary = evaluate(policy, *options, "render=true", figure=f"F2_{file}.png")
        else:
            summary = evaluate(policy, *options)
        entry = {"policy": policy, "mode": mode, "file": file, "summary": summary}
        data["evaluations"].append(entry)
        print(f"{policy} {mode} {file}: {summary['cases_passed']} of {summary['cases_evaluated']}")
    path.write_text(json.dumps(data, indent=1) + "\n")


def safety(args) -> None:
    path = RESULTS / "F4.json"
    data = json.loads(path.read_text()) if path.is_file() else {"evaluations": []}
    settings = [f"scenario.n_ships={n}" for n in args.sizes.split(",") if n]
    if args.file:
        settings += [
            f"scenario.file={args.file} scenario.file_targets={m}" for m in args.modes.split(",")
        ]
    fresh = {(p, s) for p in args.policies for s in settings}
    data["evaluations"] = [
        e for e in data["evaluations"] if (e["policy"], e["setting"]) not in fresh
    ]
    for policy in args.policies:
        for setting in settings:
            episodes = [] if "file=" in setting else [f"episodes={args.episodes}"]
            entry = {"policy": policy, "setting": setting}
            for filter_ in ("none", "rudder"):
                options = [*setting.split(), *episodes, f"safety={filter_}"]
                entry[filter_] = evaluate(policy, *options)
            data["evaluations"].append(entry)
            print(f"{policy} {setting}: done")
    path.write_text(json.dumps(data, indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("sizes", "imazu", "safety"))
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--sizes", default="2,3,4,6,8,10")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--modes", default="file,hold")
    parser.add_argument("--file", default="imazu", help="the scenario file (imazu; '' none)")
    parser.add_argument("--trained", default="", help="how the policy was trained (F3 row)")
    parser.add_argument("--label", default="", help="the F3 entry's name (default: the policy)")
    parser.add_argument(
        "--set", nargs="*", default=[], help="sizes: overrides for every evaluation"
    )
    args = parser.parse_args(argv)
    if not all(n.isdigit() and int(n) >= 2 for n in args.sizes.split(",") if n):
        parser.error(f"--sizes={args.sizes!r}: allowed comma-separated integers >= 2")
    (RESULTS / "figures").mkdir(parents=True, exist_ok=True)
    {"sizes": sizes, "imazu": imazu, "safety": safety}[args.what](args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
