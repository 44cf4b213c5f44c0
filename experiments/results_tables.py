"""The "ours" and figure cells of RESULTS.md's table, one per experiment, from the results files."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import results_figures as figures
from channel_sweep import trained_label  # experiments/, beside this script
from results_data import (
    MIN_BIN_EPISODES,
    RESULTS,
    SATURATION,
    by_name,
    finals,
    levels,
    load,
    pct,
    read,
    ships,
    summarise,
)

from marine_rl.analysis.stats import bootstrap_ci, welch_t_test


def _cell(s: dict) -> str:
    seeds = ", ".join(pct(v) for v in s["values"])
    return (
        f"{pct(s['mean'])} [{pct(s['ci'][0])}, {pct(s['ci'][1])}], IQM {pct(s['iqm'])} "
        f"(seeds {', '.join(map(str, s['seeds']))}: {seeds}; {s['episodes']} episodes each)"
    )


def _level_text(by_level: dict[float, list[float]], symbol: str) -> str:
    parts = []
    for v, rates in sorted(by_level.items()):
        a = np.array(rates)
        ci = f" [{pct(bootstrap_ci(a)[0])}, {pct(bootstrap_ci(a)[1])}]" if len(a) > 1 else ""
        parts.append(f"{symbol} = {v:g}: {pct(a.mean())}{ci} ({len(a)} seeds)")
    return "; ".join(parts)


def blocked_welch(runs: list[dict]) -> dict | None:
    """Welch over seeds of ``maddpg`` against ``maddpg_blocked``, where each has ≥ 2 seeds."""
    named = by_name(runs)
    if len(named.get("maddpg", [])) > 1 and len(named.get("maddpg_blocked", [])) > 1:
        return welch_t_test(np.array(named["maddpg"]), np.array(named["maddpg_blocked"]))
    return None


def sweep(data: dict) -> dict[str, dict]:
    """A channel sweep per training channel: seeds, test values, mean steps and success by value."""
    groups: dict[str, list] = defaultdict(list)
    for r in data["runs"]:
        groups[trained_label(r["trained_channel"])].append(r["points"])
    return {
        label: {
            "seeds": len(runs),
            "values": [p["value"] for p in runs[0]],
            "steps": np.array([[p["steps_mean"] for p in pts] for pts in runs]).mean(0),
            "success": np.array([[p["success_rate"] for p in pts] for pts in runs]).mean(0),
        }
        for label, runs in sorted(groups.items())
    }


def x5_welch(data: dict) -> dict[str, dict]:
    """Per noise level of X5_messages, Welch over seeds of its boundary share against perfect."""
    base = next((lv for lv in data["levels"] if lv["name"] == "maddpg_perfect"), None)
    if base is None:
        return {}
    a = [x["boundary_share"] for x in base["seeds"]]
    return {
        lv["name"]: welch_t_test([x["boundary_share"] for x in lv["seeds"]], a)
        for lv in data["levels"]
        if lv is not base
    }


def travel(coop: list[dict], non: list[dict]) -> dict:
    """Total travel over training seeds: Welch, and the cooperative change against the other."""
    a = np.array([f["total_path_length_mean"] for f in coop])
    b = np.array([f["total_path_length_mean"] for f in non])
    return {"welch": welch_t_test(a, b), "change": a.mean() / b.mean() - 1}


def rudder(data: dict) -> dict[str, dict]:
    """X8_rudder per mode: successful episodes, path / straight line, mean total travel."""
    modes = ("cooperative", "non_cooperative")
    return {
        "episodes": {m: sum(len(x["total_path_m"]) for x in data[m]) for m in modes},
        "ratio": {m: float(np.mean([x["path_over_straight"] for x in data[m]])) for m in modes},
        "total": {
            m: float(np.mean(np.concatenate([x["total_path_m"] for x in data[m]]))) for m in modes
        },
    }


def row_x2(runs: list[dict]) -> tuple[str, str]:
    bsc = levels(runs, "pe")
    awgn = levels(load("X5") or [], "sig", zero="maddpg_perfect")
    ours = f"BSC: {_level_text(bsc, 'P_e')}"
    if awgn:
        ours += f"<br>AWGN: {_level_text(awgn, 'σ²')}"
    ours += f" — {runs[0]['final']['episodes']} episodes per policy"
    return ours, figures.x2(bsc, awgn)


def row_sweep(exp: str) -> tuple[str, str]:
    """Mean steps (and success) by test level, one entry per training channel."""
    data = read(exp)
    parts = []
    for label, g in sweep(data).items():
        points = ", ".join(
            f"{v:g}: {a:.1f} ({pct(b)})"
            for v, a, b in zip(g["values"], g["steps"], g["success"], strict=True)
        )
        parts.append(f"**{label}** ({g['seeds']} seeds): {points}")
    ours = f"mean steps (success) by test {data['field']}:<br>" + "<br>".join(parts)
    return ours + f" — {data['episodes']} episodes per point", figures.link(exp)


def row_x5(data: dict) -> tuple[str, str]:
    parts = []
    for lv in data["levels"]:
        ci = lv["boundary_share_ci95"]
        ci = f" [{pct(ci[0])}, {pct(ci[1])}]" if ci else ""
        success = np.mean([s["success_rate"] for s in lv["seeds"]])
        parts.append(
            f"**{lv['name']}**: {pct(lv['boundary_share_mean'])}{ci} of message values "
            f"beyond ±{data['boundary']} ({len(lv['seeds'])} seeds, success {pct(success)})"
        )
    for name, t in x5_welch(data).items():
        parts.append(f"{name} vs perfect: Welch over seeds p = {t['p']:.2g}")
    return "<br>".join(parts) + f" — {data['episodes']} episodes per policy", figures.link("X5")


def row_x7(runs: list[dict]) -> tuple[str, str]:
    ours = [
        [f["success_by_encounter"][k]["rate"] * 100 for f in finals(runs, "maddpg")]
        for k in figures.ENCOUNTERS
    ]
    text = ", ".join(
        f"{k} {np.mean(v):.1f}%" for k, v in zip(figures.ENCOUNTERS, ours, strict=True)
    )
    return f"{text} (MADDPG, {len(ours[0])} seeds, mean of per-seed rates)", figures.x7(ours)


def row_x8(runs: list[dict]) -> tuple[str, str]:
    coop = finals(load("X6"), "maddpg")
    non = [r["final"] for r in runs]
    if len(coop) < 2 or len(non) < 2:
        return "needs ≥ 2 seeds in each arm", ""
    parts = []
    for key, label in (("success_rate", "success"), ("total_path_length_mean", "total travel [m]")):
        a = np.array([f[key] for f in coop])
        b = np.array([f[key] for f in non])
        t = welch_t_test(a, b)
        parts.append(
            f"{label}: cooperative {a.mean():.3g} vs non-cooperative {b.mean():.3g} "
            f"(Welch over seeds {len(a)} vs {len(b)}: t = {t['t']:.2f}, p = {t['p']:.2g})"
        )
    change = travel(coop, non)["change"]
    parts.append(f"cooperative travel {100 * change:+.1f}% against non-cooperative")
    figure = figures.x8(coop, non)
    if (RESULTS / "X8_rudder.json").is_file():
        data = read("X8_rudder")
        t, r = data["travel_welch_over_episodes"], rudder(data)
        n, ratio = r["episodes"], r["ratio"]
        parts.append(
            f"over successful episodes (the paper's unit; {n['cooperative']} vs "
            f"{n['non_cooperative']}): t = {t['t']:.2f}, p = {t['p']:.2g}; path / straight line "
            f"start→goal {ratio['cooperative']:.3f} cooperative, {ratio['non_cooperative']:.3f} "
            "non-cooperative"
        )
        figure += "<br>" + figures.link("X8 rudder", "X8_rudder")
    return "; ".join(parts), figure


def row_x11(runs: list[dict]) -> tuple[str, str]:
    """Success and collisions by fleet size; per N the figure takes the longest-trained runs."""
    named = [("maddpg_n2", f) for f in finals(load("X6"), "maddpg")]
    named += [(r["name"], r["final"]) for r in runs]  # names maddpg_n<N>[_<variant>]
    # experiment.keep_best: the best-evaluated policy, scored on the final episodes; none was
    # selected where no training-time evaluation rose above 0% (best.pt is then the first one)
    named += [
        (f"{r['name']}_selected", dict(r["best"], frames=r["final"]["frames"]))
        for r in runs
        if "best" in r and r["best"]["selection_success_rate"] > 0
    ]
    grouped: dict[str, list[dict]] = defaultdict(list)
    for name, final in named:
        grouped[name].append(final)
    parts, best = [], {}
    for name, fs in sorted(grouped.items(), key=lambda kv: (kv[0].split("_")[1], kv[0])):
        n, frames = ships(name), fs[0]["frames"]
        how = "best-evaluated policies within " if name.endswith("_selected") else ""
        parts.append(
            f"N = {n} ({how}{frames / 1e3:.0f}k frames): success "
            f"{pct(np.mean([f['success_rate'] for f in fs]))}, collisions "
            f"{pct(np.mean([f['collision_rate'] for f in fs]))} ({len(fs)} seed(s))"
        )
        if not name.endswith("_selected") and (n not in best or frames > best[n][0]["frames"]):
            best[n] = fs
    selected = {ships(name): fs for name, fs in grouped.items() if name.endswith("_selected")}
    return "; ".join(parts), figures.x11(best, selected)


def row_x9(r: dict) -> str:
    width = r["bins"][1]["dr_low"] - r["bins"][0]["dr_low"]
    turns = ", ".join(
        f"{b['dr_low']:.0f}–{b['dr_low'] + width:.0f} m: {b['max_turn_deg_median']:.0f}°"
        for b in r["bins"]
        if b["episodes"] >= MIN_BIN_EPISODES
    )
    where = (
        f"no threshold: no episode crossed without a course change above {r['max_turn_deg']:g}°"
        if r["threshold_m"] is None
        else f"{r['threshold_m']:.1f} m [{r['threshold_ci95_m'][0]:.1f}, "
        f"{r['threshold_ci95_m'][1]:.1f}]"
    )
    return (
        f"{where} ({r['episodes']} head-on/crossing episodes); median largest course "
        f"change before the closest approach by abs(R_a − R_b): {turns}"
    )


def row_x10(runs: list[dict]) -> str:
    parts = []
    for r in runs:
        reg = r["regression_before_meeting"]
        parts.append(
            f"{Path(r['policy']).name}: norm vs distance to P before the meeting slope "
            f"{reg['slope_per_m']:.4f}/m (r = {reg['r']:.2f}, p = {reg['p']:.1g}, "
            f"{reg['samples']} samples); mean norm {r['norm_before_meeting_mean']:.2f} "
            f"before, {r['norm_after_meeting_mean']:.2f} after the meeting; all three "
            f"elements beyond ±{SATURATION:g} in {pct(r['saturated_after_meeting'])} of messages "
            f"after it ({r['episodes']} episodes)"
        )
    return "<br>".join(parts)


def row_generic(exp: str, title: str, runs: list[dict]) -> tuple[str, str]:
    ours = "<br>".join(f"**{name}**: {_cell(s)}" for name, s in summarise(runs).items())
    t = blocked_welch(runs)
    if t is not None:
        ours += f"<br>maddpg vs maddpg_blocked: Welch over seeds t = {t['t']:.2f}, p = {t['p']:.2g}"
    if not any(r["curve"] for r in runs):
        return ours, ""
    return ours, figures.learning(exp, title, runs)


def cells(meta: dict[str, tuple[str, str, str]]) -> tuple[dict[str, str], dict[str, str]]:
    """Per experiment id the "ours" and the figure cell; ``meta``: id -> (figure, what, command)."""
    handlers = {"X2": row_x2, "X7": row_x7, "X8": row_x8, "X11": row_x11}
    ours, figure = {}, {}
    for exp, (fig, what, command) in meta.items():
        runs = load("X6" if exp == "X7" else exp)
        figure[exp] = figures.link(exp)
        if runs is None:
            ours[exp], figure[exp] = f"not run yet ({command})", ""
        elif exp == "X10":
            ours[exp] = row_x10(runs)
        elif exp == "X9":
            ours[exp] = row_x9(read("X9"))
        elif exp == "X5" and (RESULTS / "X5_messages.json").is_file():
            ours[exp], figure[exp] = row_x5(read("X5_messages"))
        elif exp == "X5":
            ours[exp] = f"runs collected, messages not analysed yet ({command})"
            figure[exp] = ""
        elif exp in ("X3", "X4"):
            ours[exp], figure[exp] = row_sweep(exp)
        elif exp in handlers:
            ours[exp], figure[exp] = handlers[exp](runs)
        else:
            ours[exp], figure[exp] = row_generic(exp, f"{exp} ({fig}): {what}", runs)
    return ours, figure
