"""RESULTS.md rows F1–F5 (issue 17, beyond the paper): safe passing with the ego frame and AIS,
the Imazu cases, one fleet policy at any N, the runtime safety filter, the learning cost against
N; from the results files under experiments/results/.

- F1: ``F1.json`` (experiments/seeds.py) and ``F1_shipped.json`` (the shipped two-ship policy
  re-scored with the same metrics: ``python -m marine_rl.evaluate collision_maddpg
  episodes=2000``).
- F2: ``F2.json``: per policy and mode the JSON of ``python -m marine_rl.evaluate <policy>
  scenario.file=imazu [scenario.file_targets=hold]``.
- F3: ``F3.json``: per entry (a recipe) and seed, the evaluation JSON per fleet size.
- F4: ``F4.json``: per policy and setting (a fleet size, or a scenario file and mode) the
  evaluation JSON without (``none``) and with (``rudder``) the safety filter.
- F5: ``F5.json`` (experiments/seeds.py, runs named ``maddpg_fleet_n<N>``): the frames to the
  first training-time evaluation at or above ``LEVEL``, beside the fixed-N path's runs of X6
  (N = 2) and X11 (N = 3, 4, 6; per N the longest-trained).
"""

from __future__ import annotations

import numpy as np
import results_figures as figures
from results_data import (
    FIGURES,
    RESULTS,
    first_reached,
    load,
    pct,
    read,
    ships,
    summarise,
    worst_encounter,
)

from marine_rl.analysis.plots import frames_to_level

#: F5's success level: the frames to the first training-time evaluation at or above it
LEVEL = 0.9
#: scenario.file_targets -> how the row names the mode
MODES = {"file": "every ship learned", "hold": "targets hold course and stay silent"}


def _below(final: dict, limit: str = "below_2L") -> float:
    return final["closest_approach_L"][limit]


def _by_encounter(fs: list[dict]) -> str:
    """Per encounter type, the seeds' mean median closest approach and share below 2 L."""
    out = []
    for kind in fs[0]["closest_approach_by_encounter_L"]:
        rows = [f["closest_approach_by_encounter_L"][kind] for f in fs]
        median = np.mean([r["median"] for r in rows])
        below = pct(np.mean([r["below_2L"] for r in rows]))
        out.append(f"{kind.replace('_', '-')} {median:.2f} L ({below})")
    return ", ".join(out)


def row_f1(runs: list[dict]) -> str:
    """Per run name: success over seeds, collisions, the worst encounter, the share of
    episodes whose closest approach fell below 2 L and its median."""
    parts = []
    for name, s in summarise(runs).items():
        fs = [r["final"] for r in runs if r["name"] == name]
        seeds = ", ".join(pct(v) for v in s["values"])
        parts.append(
            f"**{name}**: success {pct(s['mean'])} [{pct(s['ci'][0])}, {pct(s['ci'][1])}] "
            f"(seeds {', '.join(map(str, s['seeds']))}: {seeds}); collisions "
            f"{pct(np.mean([f['collision_rate'] for f in fs]))} (worst seed "
            f"{pct(max(f['collision_rate'] for f in fs))}); worst encounter "
            f"{pct(min(worst_encounter(f) for f in fs))} (over seeds and types); closest "
            f"approach below 2 L in {pct(np.mean([_below(f) for f in fs]))} of episodes (worst "
            f"seed {pct(max(_below(f) for f in fs))}), median "
            f"{np.mean([f['closest_approach_L']['median'] for f in fs]):.2f} L; COLREGs "
            f"compliance {pct(np.mean([f['colregs_compliance_rate'] for f in fs]))}; by "
            f"encounter, median closest approach (below 2 L): {_by_encounter(fs)}; "
            f"{s['episodes']} episodes each"
        )
    if (RESULTS / "F1_shipped.json").is_file():
        f = read("F1_shipped")
        overtaking = f["closest_approach_by_encounter_L"]["overtaking"]
        parts.append(
            f"**shipped collision_maddpg** (earth frame, no sensing; {f['episodes']} episodes): "
            f"success {pct(f['success_rate'])}, collisions {pct(f['collision_rate'])}, closest "
            f"approach below 2 L in {pct(_below(f))} (overtaking {pct(overtaking['below_2L'])}, "
            f"median {overtaking['median']:.2f} L), COLREGs compliance "
            f"{pct(f['colregs_compliance_rate'])}"
        )
    return "<br>".join(parts)


def row_f2(data: dict) -> str:
    """Per policy and mode: cases passed of those it plays, and the closest approach per case."""
    parts = []
    for entry in data["evaluations"]:
        s = entry["summary"]
        played = [r for r in s["cases"] if "skipped" not in r]
        closest = ", ".join(
            f"{r['case']}: {r['closest_approach_L']:.1f}{'' if r['passed'] else '✗'}"
            for r in played
        )
        parts.append(
            f"**{entry['policy']}** on `{entry['file']}`, {MODES[entry['mode']]}: "
            f"{s['cases_passed']} of {len(played)} "
            f"played cases passed ({s['cases_total']} in the file; closest approach [L] per "
            f"case, ✗ failed: {closest})"
        )
    return "<br>".join(parts)


def _f3_size(values: list[dict]) -> str:
    """One fleet size over a recipe's seeds: mean success (the seeds' range), collisions and
    the share of episodes whose closest approach fell below 2 L."""
    success = [v["success_rate"] for v in values]
    collisions = [v["collision_rate"] for v in values]
    close = pct(float(np.mean([_below(v) for v in values])))
    if len(values) == 1:
        return f"{pct(success[0])} ({pct(collisions[0])} collisions, {close} below 2 L)"
    return (
        f"{pct(float(np.mean(success)))} (seeds {pct(min(success))}–{pct(max(success))}; "
        f"collisions {pct(float(np.mean(collisions)))}, worst seed {pct(max(collisions))}; "
        f"{close} below 2 L)"
    )


def row_f3(data: dict) -> str:
    """Per entry (a recipe, one policy per seed): success and collisions per fleet size."""
    parts = []
    for entry in data["entries"]:
        runs = entry["runs"]
        sizes = sorted(runs[0]["by_size"], key=int)
        cells = [f"N = {n}: {_f3_size([r['by_size'][n] for r in runs])}" for n in sizes]
        seeds = f"; {len(runs)} seeds" if len(runs) > 1 else ""
        episodes = runs[0]["by_size"][sizes[0]]["episodes"]
        parts.append(
            f"**{entry['label']}** ({entry['trained']}{seeds}, {episodes} episodes each): "
            + "; ".join(cells)
        )
    return "<br>".join(parts)


def _arrow(before: float, after: float) -> str:
    return f"{pct(before)} → {pct(after)}"


def _f4_entry(entry: dict) -> str:
    """One policy and setting, without → with the filter."""
    off, on = entry["none"], entry["rudder"]
    head = f"**{entry['policy']}**, `{entry['setting']}`"
    share = f"the filter steered {pct(on['safety']['override_share'])} of the ship-steps"
    if "cases" in off:
        collided = [sum(r.get("collision_rate", 0) > 0 for r in e["cases"]) for e in (off, on)]
        return (
            f"{head}: cases passed {off['cases_passed']} → {on['cases_passed']} of "
            f"{off['cases_evaluated']}, cases with a collision {collided[0]} → {collided[1]}; "
            + share
        )
    encounters = ", ".join(
        f"{kind.replace('_', '-')} {_arrow(off['success_by_encounter'][kind]['rate'], v['rate'])}"
        for kind, v in on["success_by_encounter"].items()
    )
    return (
        f"{head} ({off['episodes']} episodes): success "
        f"{_arrow(off['success_rate'], on['success_rate'])}, collisions "
        f"{_arrow(off['collision_rate'], on['collision_rate'])}, closest approach below 2 L "
        f"{_arrow(off['inside_safe_distance_rate'], on['inside_safe_distance_rate'])}"
        + (f" (by encounter: {encounters})" if encounters else "")
        + f"; {share}"
    )


def row_f4(data: dict) -> str:
    """Per policy and setting: the policy's numbers without → with the safety filter."""
    return "<br>".join(_f4_entry(e) for e in data["evaluations"])


def _reach(runs: list[dict]) -> dict[int, list[tuple[float | None, float, float | None]]]:
    """Per fleet size, each seed's (frames of its first evaluation at or above ``LEVEL`` or
    None, frames trained, wall clock to it [s] where the file has it); per size only the
    longest-trained run name."""
    longest: dict[int, list[dict]] = {}
    for r in runs:
        n = ships(r["name"]) if "_n" in r["name"] else 2
        best = longest.get(n)
        if best is None or r["final"]["frames"] > best[0]["final"]["frames"]:
            longest[n] = [x for x in runs if x["name"] == r["name"]]
    out = {}
    for n, rs in sorted(longest.items()):
        out[n] = []
        for r in rs:
            i = first_reached(r, lambda v: v >= LEVEL)
            seconds = r.get("curve_seconds")
            out[n].append(
                (
                    None if i is None else r["curve"][i][0],
                    r["final"]["frames"],
                    None if i is None or not seconds else seconds[i],
                )
            )
    return out


def _frames(k: float) -> str:
    return f"{k / 1e6:.2f}M" if k >= 1e6 else f"{k / 1e3:.0f}k"


def row_f5(fleet: dict, fixed: dict) -> str:
    """Per series and N: the seeds' frames to ``LEVEL`` (or "not in <budget>"), with the wall
    clock where recorded."""
    parts = []
    for label, by_size in (("fleet policy (F1 recipe)", fleet), ("fixed-N path (X6, X11)", fixed)):
        cells = []
        for n, seeds in by_size.items():
            each = ", ".join(
                f"not in {_frames(b)}"
                if f is None
                else _frames(f) + (f" ({t / 60:.1f} min)" if t is not None else "")
                for f, b, t in seeds
            )
            cells.append(f"N = {n}: {each}")
        parts.append(f"**{label}**: " + "; ".join(cells))
    return "<br>".join(parts)


def f5_figure(fleet: dict, fixed: dict) -> str:
    series = {
        "fleet policy, F1 recipe (F5)": fleet,
        "fixed-N path, paper scenario (X6, X11)": fixed,
    }
    frames_to_level(
        {
            label: {n: [(f, b) for f, b, _ in seeds] for n, seeds in by_size.items()}
            for label, by_size in series.items()
        },
        FIGURES / "F5.png",
        f"F5: frames to the first evaluation at {LEVEL:.0%} success",
    )
    return figures.link("F5")


def cells() -> tuple[dict[str, str], dict[str, str]]:
    """The "ours" and figure cells of the F rows (a row without its file says so)."""
    ours, figure = {}, {}
    runs = load("F1")
    ours["F1"] = row_f1(runs) if runs else "not run yet"
    figure["F1"] = ""
    ours["F2"] = row_f2(read("F2")) if (RESULTS / "F2.json").is_file() else "not run yet"
    figure["F2"] = (
        figures.link("F2", "F2_imazu") if (RESULTS / "figures" / "F2_imazu.png").is_file() else ""
    )
    ours["F3"] = row_f3(read("F3")) if (RESULTS / "F3.json").is_file() else "not run yet"
    figure["F3"] = ""
    ours["F4"] = row_f4(read("F4")) if (RESULTS / "F4.json").is_file() else "not run yet"
    figure["F4"] = ""
    runs = load("F5")
    if runs:
        fixed = _reach([r for r in load("X6") if r["name"] == "maddpg"] + load("X11"))
        fleet = _reach(runs)
        ours["F5"], figure["F5"] = row_f5(fleet, fixed), f5_figure(fleet, fixed)
    else:
        ours["F5"], figure["F5"] = "not run yet", ""
    return ours, figure
