"""What RESULTS.md is made from: the results files, how they are read, and the fixed numbers."""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from marine_rl.analysis.stats import bootstrap_ci, iqm

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
FIGURES = RESULTS / "figures"
TRAIN_SPEED = ROOT / "benchmarks" / "results" / "train_speed.json"

#: the paper's published numbers (rates as fractions)
PAPER = {
    "x1_maddpg": 0.842,
    "x1_blocked": 0.05,  # an upper bound: "< 5%"
    "x4_steps_20db": 12.5,
    "x4_cliff_db": 5.8,
    "x6_maddpg": 0.793,
    "x6_ddpg": 0.527,
    "x7_head_on": 0.798,
    "x7_crossing": 0.773,
    "x7_overtaking": 0.834,
    "x8_travel_saving": 0.13,
    "x9_threshold_m": 23.7,
}
#: Lowe et al. 2017 on simple_speaker_listener (MADDPG; their DDPG), openai/maddpg's budget
LOWE = {
    "reach": 0.84,
    "final_distance": 0.133,
    "ddpg_reach": 0.32,
    "ddpg_final_distance": 0.456,
    "episodes": 60_000,
    "steps": 25,
}
#: our goals past the paper (RESULTS.md, Goals past the paper), and the tests' significance level
GOALS = {
    "navigation": 0.95,
    "collision_success": 0.95,
    "collision_rate": 0.01,
    "encounter": 0.9,
    "four_ships": 0.9,
    "alpha": 0.05,
}
#: measured numbers with no results file behind them (from docs/training.md); give them one
UNSOURCED = {
    "x1_frozen_seed2": 0.10,  # navigation seed 2 without the logit penalty
}
#: the collision scenario's default goal distance beyond P [m] (scenario.goal_distance)
GOAL_DISTANCE_M = 30.0
#: bins of X9 with fewer episodes are left out of its medians
MIN_BIN_EPISODES = 20
#: a message saturates where every element is beyond ± this (marine_rl.analysis.messages; X10)
SATURATION = 0.9


def read(name: str) -> dict:
    """``experiments/results/<name>.json``; FileNotFoundError where it is not there."""
    return json.loads((RESULTS / f"{name}.json").read_text())


def parse_policy_args(description: str, argv: list[str] | None) -> argparse.Namespace:
    """The command line of a script that scores policies: run or model directories,
    ``--episodes`` (1000) held-out episodes from ``--seed`` (20 000)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("policies", nargs="+", type=Path)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=20_000, help="held-out evaluation seed")
    return parser.parse_args(argv)


def write_policy_rows(name: str, fresh: list[dict], **extra) -> None:
    """``experiments/results/<name>.json`` with ``fresh`` rows in place of the earlier rows of
    the same ``policy`` (the others kept) under ``runs``, and ``extra`` entries beside them."""
    path = RESULTS / f"{name}.json"
    named = {r["policy"] for r in fresh}
    kept = read(name)["runs"] if path.is_file() else []
    RESULTS.mkdir(parents=True, exist_ok=True)
    rows = [r for r in kept if r["policy"] not in named] + fresh
    path.write_text(json.dumps({"runs": rows, **extra}, indent=1) + "\n")


def load(exp: str) -> list[dict] | None:
    """The runs of a results file (a file of one result: that result), None where none."""
    if not (RESULTS / f"{exp}.json").is_file():
        return None
    data = read(exp)
    return data.get("runs", [data])


def pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def by_name(runs: list[dict], key: str = "success_rate") -> dict[str, list[float]]:
    """Per run name, the per-seed final ``key``."""
    out: dict[str, list[float]] = defaultdict(list)
    for r in runs:
        out[r["name"]].append(r["final"][key])
    return out


def finals(runs: list[dict] | None, name: str) -> list[dict]:
    """The final evaluations of the runs called ``name``."""
    return [r["final"] for r in runs or [] if r["name"] == name]


def mean(rows: list[dict], key: str) -> float:
    return float(np.mean([row[key] for row in rows]))


def encounters(fs: list[dict]) -> dict[str, float]:
    """Per encounter type, the mean over evaluations of its success rate."""
    return {
        k: float(np.mean([f["success_by_encounter"][k]["rate"] for f in fs]))
        for k in fs[0]["success_by_encounter"]
    }


def worst_encounter(final: dict) -> float:
    """The lowest success rate over the encounter types of one evaluation."""
    return min(v["rate"] for v in final["success_by_encounter"].values())


def override(run: dict, key: str) -> str | None:
    """The value a run's command line set for ``key`` (e.g. ``experiment.frames``), if any."""
    return next((o.split("=", 1)[1] for o in run["overrides"] if o.startswith(f"{key}=")), None)


def ships(name: str) -> int:
    """The fleet size in a run name such as ``maddpg_n4_1500k_best``."""
    return int(name.split("_n")[1].split("_")[0])


def first_reached(run: dict, reached: Callable[[float], bool]) -> int | None:
    """The index in ``run["curve"]`` (training-time evaluations, ``(frames, success)``) of the
    first evaluation whose success ``reached`` accepts, or None."""
    return next((i for i, (_, s) in enumerate(run["curve"]) if reached(s)), None)


def level(name: str, prefix: str) -> float | None:
    """The numeric level in a run name such as ``maddpg_bsc_pe0.1`` (prefix ``pe``)."""
    tail = name.rsplit("_", 1)[-1]
    return float(tail[len(prefix) :]) if tail.startswith(prefix) else None


def levels(runs: list[dict], prefix: str, zero: str | None = None) -> dict[float, list[float]]:
    """Per-seed success by level; ``zero``: the run name that stands for level 0."""
    out: dict[float, list[float]] = {}
    for name, values in by_name(runs).items():
        value = 0.0 if name == zero else level(name, prefix)
        if value is not None:
            out[value] = values
    return out


def summarise(runs: list[dict], key: str = "success_rate") -> dict[str, dict]:
    """Per run name: seeds, per-seed values, mean, IQM, interval, episodes per evaluation."""
    grouped: dict[str, list[dict]] = defaultdict(list)
    for r in runs:
        grouped[r["name"]].append(r)
    out = {}
    for name, rs in sorted(grouped.items()):
        values = np.array([r["final"][key] for r in rs])
        if len(rs) > 1:
            ci = bootstrap_ci(values)
        else:
            ci = tuple(rs[0]["final"].get("success_ci95", (np.nan, np.nan)))
        out[name] = {
            "seeds": [r["seed"] for r in rs],
            "values": values.tolist(),
            "mean": float(values.mean()),
            "iqm": iqm(values),
            "ci": ci,
            "episodes": rs[0]["final"]["episodes"],
        }
    return out
