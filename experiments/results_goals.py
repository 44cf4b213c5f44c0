"""The goals past the paper: their table cells and the numbers of their notes in RESULTS.md."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from results_data import (
    GOAL_DISTANCE_M,
    GOALS,
    RESULTS,
    encounters,
    finals,
    load,
    mean,
    override,
    pct,
    read,
    worst_encounter,
)
from results_tables import travel

from marine_rl.analysis.stats import bootstrap_ci, welch_t_test

#: the default-geometry run trained twice as long (goals.json)
LONG_RUN = "maddpg_awgn_1200k"
#: the four-ship note's oscillation: the range of the last training-time evaluations in this span
SWING_FRAMES = 400_000


def _moves_goals(run: dict) -> bool:
    """A run trained on another geometry: goals moved by ``scenario.goal_distance``."""
    return override(run, "scenario.goal_distance") is not None


def _met(f: dict) -> bool:
    return (
        f["success_rate"] >= GOALS["collision_success"]
        and f["collision_rate"] <= GOALS["collision_rate"]
        and worst_encounter(f) >= GOALS["encounter"]
    )


def _four_ships() -> dict | None:
    """X11's four-ship runs: the longest- and shortest-trained, and the best-evaluated policies."""
    four = [r for r in load("X11") or [] if r["name"].startswith("maddpg_n4")]
    if not four:
        return None
    frames = [r["final"]["frames"] for r in four]
    selected = [r for r in four if "best" in r]
    best = np.array([r["best"]["success_rate"] for r in selected])
    if len(best) > 1:
        ci = bootstrap_ci(best)
    else:  # one seed: its Wilson interval over the episodes
        ci = selected[0]["best"]["success_ci95"] if selected else None
    return {
        "runs": [r for r in four if r["final"]["frames"] == max(frames)],
        "shortest": [r for r in four if r["final"]["frames"] == min(frames)],
        "frames": max(frames),
        "selected": selected,
        "best": best,
        "ci": ci,
    }


def _collision_cell() -> tuple[str, bool] | None:
    goals = load("goals")
    runs = [("X6", r) for r in load("X6") or [] if r["name"] == "maddpg"]
    # the default geometry only: runs that move the goals (goal_distance) test what limits it
    runs += [("goals", r) for r in goals or [] if not _moves_goals(r)]
    if not runs:
        return None
    defaults = [r["final"] for exp, r in runs if exp == "X6"]
    exp, best = max(runs, key=lambda er: er[1]["final"]["success_rate"])
    f = best["final"]
    measured = (
        f"defaults, mean of {len(defaults)} seeds: success "
        f"{pct(mean(defaults, 'success_rate'))}, collisions "
        f"{pct(mean(defaults, 'collision_rate'))}, worst encounter "
        f"{pct(np.mean([worst_encounter(d) for d in defaults]))}; best run ({exp} {best['name']} "
        f"seed {best['seed']}): {pct(f['success_rate'])}, collisions {pct(f['collision_rate'])}, "
        f"worst encounter {pct(worst_encounter(f))}"
    )
    moved = [r for r in goals or [] if _moves_goals(r)]
    if moved:
        fs = [r["final"] for r in moved]
        measured += (
            f"; another geometry, goals moved apart (`scenario.goal_distance="
            f"{override(moved[0], 'scenario.goal_distance')}`, {len(fs)} seeds): success "
            f"{pct(mean(fs, 'success_rate'))}, collisions {pct(mean(fs, 'collision_rate'))}, "
            f"worst encounter {pct(np.mean([worst_encounter(x) for x in fs]))}"
        )
    return measured, all(_met(d) for d in defaults)


def _travel_cell() -> tuple[str, bool | str] | None:
    coop, non = finals(load("X6"), "maddpg"), [r["final"] for r in load("X8") or []]
    if len(coop) < 2 or len(non) < 2:
        return None
    t = travel(coop, non)
    p = t["welch"]["p"]
    measured = f"{100 * t['change']:+.1f}%: Welch over seeds p = {p:.2g}"
    met: bool | str = bool(t["change"] < 0 and p < GOALS["alpha"])
    if (RESULTS / "X8_rudder.json").is_file():
        te = read("X8_rudder")["travel_welch_over_episodes"]
        measured += f", over episodes (the paper's test) p = {te['p']:.2g} (X8)"
        if te["p"] < GOALS["alpha"]:
            met = f"over episodes{' and seeds' if met else ' only'}"
    return measured, met


def _four_ships_cell() -> tuple[str, bool] | None:
    four = _four_ships()
    if four is None:
        return None
    final = [r["final"]["success_rate"] for r in four["runs"]]
    measured = (
        f"final policies ({four['frames'] / 1e3:.0f}k frames, {len(final)} seeds): "
        f"{pct(np.mean(final))} ({', '.join(pct(v) for v in final)})"
    )
    met = np.mean(final) >= GOALS["four_ships"]
    selected, sel = four["selected"], four["best"]
    if selected:
        lo, hi = four["ci"]
        chosen = ", ".join(f"{r['best']['frames'] / 1e3:.0f}k" for r in selected)
        measured += (
            f"; best-evaluated policies (`experiment.keep_best`, chosen on the "
            f"training-time evaluations at {chosen} frames) on "
            f"the {selected[0]['best']['episodes']} final episodes, {len(sel)} seeds: "
            f"{pct(sel.mean())} [{pct(lo)}, {pct(hi)}] ({', '.join(pct(v) for v in sel)}), "
            f"collisions {pct(np.mean([r['best']['collision_rate'] for r in selected]))}"
        )
        met = met or sel.mean() >= GOALS["four_ships"]
    return measured + " (X11)", met


def _navigation_cell() -> tuple[str, bool] | None:
    nav = [f["success_rate"] for f in finals(load("X1"), "maddpg")]
    if not nav:
        return None
    measured = f"{pct(np.mean(nav))} mean over {len(nav)} seeds (X1)"
    return measured, np.mean(nav) >= GOALS["navigation"]


def cells() -> tuple[dict[str, str], dict[str, str]]:
    """Per goal (navigation, collision, travel, four_ships): the measured and the met cell."""
    measured, met = {}, {}
    for goal, cell in (
        ("navigation", _navigation_cell()),
        ("collision", _collision_cell()),
        ("travel", _travel_cell()),
        ("four_ships", _four_ships_cell()),
    ):
        if cell is not None:  # met: True, False, or a qualified yes ("over episodes only")
            measured[goal] = cell[0]
            met[goal] = cell[1] if isinstance(cell[1], str) else ("yes" if cell[1] else "**no**")
    return measured, met


def collision_note() -> SimpleNamespace:
    """The numbers of the collision goal's note: where and why the collisions happen."""
    x6 = [r for r in read("X6")["runs"] if r["name"] == "maddpg"]
    goals = read("goals")["runs"]
    failures = read("collision_failures")
    perfect = next(r for r in goals if r["name"] == "maddpg_perfect")
    long = next(r for r in goals if r["name"] == LONG_RUN)
    moved_runs = [r for r in goals if _moves_goals(r)]
    moved = [r["final"] for r in moved_runs]
    distance = float(override(moved_runs[0], "scenario.goal_distance"))
    overtaking = failures["summary_mean_over_policies"]["overtaking"]
    defaults = [r["final"] for r in x6]
    rates = [[f["collision_rate"] for f in fs] for fs in (moved, defaults)]
    return SimpleNamespace(
        all_failures=np.mean([f["success_rate"] + f["collision_rate"] for f in defaults]),
        overtaking=overtaking,
        policies=len(failures["runs"]),
        episodes=failures["episodes"],
        perfect=SimpleNamespace(seed=perfect["seed"], **perfect["final"]),
        awgn=next(r["final"] for r in x6 if r["seed"] == perfect["seed"]),
        x6_frames=defaults[0]["frames"],
        x6_overtaking=encounters(defaults)["overtaking"],
        long=SimpleNamespace(
            seed=long["seed"], worst=worst_encounter(long["final"]), **long["final"]
        ),
        long_best=next(r["best"] for r in goals if r["name"] == f"{LONG_RUN}_best"),
        moved=SimpleNamespace(
            distance=distance,
            gap=overtaking["goal_gap_m_other"] * distance / GOAL_DISTANCE_M,
            seeds=len(moved),
            success=mean(moved, "success_rate"),
            overtaking=encounters(moved)["overtaking"],
            collisions=mean(moved, "collision_rate"),
            p=welch_t_test(*rates)["p"],
            best_collisions=min(rates[0]),
        ),
    )


def four_ships_note() -> SimpleNamespace:
    """The numbers of the four-ship goal's note: the oscillation and the best-evaluated policies."""
    four = _four_ships()
    if four is None:
        raise FileNotFoundError(RESULTS / "X11.json")
    final = [r["final"]["success_rate"] for r in four["runs"]]
    first = four["runs"][0]
    window = [s for frames, s in first["curve"] if frames >= first["curve"][-1][0] - SWING_FRAMES]
    return SimpleNamespace(
        frames=four["frames"],
        seed=first["seed"],
        window=SWING_FRAMES,
        swing_lo=min(window),
        swing_hi=max(window),
        lo=min(final),
        hi=max(final),
        mean=np.mean(final),
        seeds=len(final),
        best=four["best"].mean(),
        best_lo=four["ci"][0],
        best_hi=four["ci"][1],
        best_min=four["best"].min(),
        best_max=four["best"].max(),
        best_over=int((four["best"] >= GOALS["four_ships"]).sum()),
        episodes=four["selected"][0]["best"]["episodes"],
        short_frames=four["shortest"][0]["final"]["frames"],
        short=np.mean([r["final"]["success_rate"] for r in four["shortest"]]),
    )
