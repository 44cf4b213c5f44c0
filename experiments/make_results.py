"""Regenerate RESULTS.md (and its figures) from the committed results under experiments/results/.

    python experiments/make_results.py

Every experiment of SPEC §X has a row. A row with no results file says so instead of a number.
Intervals over training seeds are 95% percentile-bootstrap intervals of the mean (2000 resamples);
with a single seed the row gives that run's 95% Wilson interval over its evaluation episodes.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from channel_sweep import trained_label  # experiments/, beside this script

from marine_rl.analysis.plots import grouped_bars, learning_curves, rates_vs_level
from marine_rl.analysis.stats import bootstrap_ci, iqm, welch_t_test

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"
FIGURES = RESULTS / "figures"

#: id -> (paper figure, what, the paper's number, results file, command)
EXPERIMENTS = {
    "X1": (
        "Fig. 3b",
        "navigation N=1, success by algorithm and channel",
        "MADDPG 84.2%, blocked < 5%",
        "python experiments/seeds.py X1 --scenario navigation --algos maddpg,iddpg,mappo "
        "--seeds 0-4; ... --algos maddpg --channel blocked --seeds 0-4",
    ),
    "X2": (
        "Fig. 3e",
        "navigation trained under BSC P_e / AWGN σ²: success",
        "falls with P_e",
        "python experiments/seeds.py X2 --scenario navigation --channel bsc --tag pe0.1 --set "
        "channel.p_e=0.1 experiment.frames=100000 --seeds 0-4 (and p_e = 0, 0.2, 0.3); AWGN: "
        "the X5 runs",
    ),
    "X3": (
        "Fig. 3f",
        "BSC policies tested across P_e: steps to goal",
        "rises with P_e",
        "python experiments/channel_sweep.py X3 --channel bsc --field p_e --values "
        "0,0.1,0.2,0.3,0.4,0.5 runs/X2/maddpg_bsc_pe*_s[0-4]",
    ),
    "X4": (
        "Fig. 3g",
        "AWGN policies tested across SNR: steps to goal",
        "≈ 12.5 at 20 dB, failure below ≈ 5.8 dB",
        "python experiments/channel_sweep.py X4 --channel awgn --field snr_db --values "
        "0,2.5,5,7.5,10,15,20 runs/X5/maddpg_*_s[0-4]",
    ),
    "X5": (
        "Fig. 3h",
        "speaker message values per noise level, 12 seeds",
        "more boundary values (±1) at higher noise",
        "python experiments/seeds.py X5 --scenario navigation --channel awgn --tag sig0.3 --set "
        "channel.snr_db=null +channel.sigma2=0.3 experiment.frames=100000 --seeds 0-11 (and "
        "sig1.0, and --channel perfect); python experiments/x5_messages.py runs/X5",
    ),
    "X6": (
        "Fig. 4c",
        "collision N=2 (AWGN 10 dB), success by algorithm",
        "MADDPG 79.3%, DDPG 52.7%",
        "python experiments/seeds.py X6 --scenario collision --algos maddpg,iddpg,mappo "
        "--seeds 0-4; ... --algos maddpg --channel blocked --seeds 0-4",
    ),
    "X7": (
        "Fig. 4i",
        "collision success per encounter (MADDPG)",
        "head-on 79.8, crossing 77.3, overtaking 83.4%",
        "from X6",
    ),
    "X8": (
        "Fig. 4f,g,j",
        "cooperative vs non-cooperative: success and travel t-tests",
        "success p > 0.05; travel 13% shorter, significant",
        "python experiments/seeds.py X8 --scenario collision --tag noncoop "
        "--set scenario.cooperative=false (cooperative arm: X6 MADDPG); python "
        "experiments/x8_rudder.py --coop runs/X6/maddpg_s{0..4} --noncoop "
        "runs/X8/maddpg_noncoop_s{0..4}",
    ),
    "X9": (
        "§5.3",
        "bow crossing: threshold on abs(R_a − R_b) without manoeuvring",
        "23.7 m",
        "python experiments/x9_bow_crossing.py models/collision_maddpg",
    ),
    "X10": (
        "Fig. 4h,k,l",
        "message norm vs step / distance to the meeting point",
        "positive slope; norms saturate near √3 after the meeting",
        "python experiments/x10_messages.py models/collision_maddpg",
    ),
    "X11": (
        "beyond",
        "collision with N = 3, 4, 6 ships",
        "— (goal: 4 ships ≥ 90%)",
        "python experiments/seeds.py X11 --scenario collision --tag n3 --set scenario.n_ships=3 "
        "--seeds 0-4; ... --tag n4_1500k_best --set scenario.n_ships=4 experiment.frames=1500000 "
        "experiment.keep_best=true --seeds 0-4 (n4: 600k frames, seed 0); ... --tag "
        "n6_1500k_best --set scenario.n_ships=6 experiment.frames=1500000 "
        "experiment.keep_best=true --seeds 0, continued to 3M frames as n6_3000k_best "
        "(its run directory started from a copy of n6_1500k_best's checkpoint); N = 2 is X6",
    ),
    "X12": (
        "beyond",
        "MADDPG on mpe_speaker_listener: target reach",
        "≈ 84% (Lowe et al. 2017)",
        "python experiments/seeds.py X12 --scenario mpe_speaker_listener --tag lr5e-4 --set "
        "algo.lr_actor=5e-4 algo.lr_critic=1e-3 algo.ou_sigma=0.3 experiment.frames=300000",
    ),
}
#: where ours differs from the paper, and the measurement that explains it
NOTES = {
    "X1": "IDDPG (99.1%) and MAPPO (98.8%; 5 seeds each) learn navigation as well as MADDPG "
    "here. Blocked channel (43.4%, 5 seeds): the success rule (target reached within 25 steps, "
    "SPEC N4) lets a ship that hears nothing tour the landmarks; the first landmark it reaches "
    "is the target in 1 − wrong_landmark_first = 35.0% of the episodes (chance: 33.3%), against "
    "94–98% with the channel (docs/training.md). Without the logit penalty (now a navigation "
    "default) seeds 1 and 2 froze with saturated actors at 47% and 10%.",
    "X2": "Reproduced: success falls with the training P_e (89.8% → 78.8% → 68.7% → 50.8% at "
    "P_e = 0, 0.1, 0.2, 0.3; 5 seeds each) and with the training σ² (94.4% → 89.8% → 76.5% at "
    "σ² = 0, 0.3, 1; 12 seeds each). Seeds vary (P_e = 0: 65–98%); 100k frames per run "
    "(perfect-channel navigation passes 95% at 77k). Before the fix of this issue every BSC "
    "speaker stayed at its initialisation: TorchRL runs a loss's forward under "
    "ExplorationType.DETERMINISTIC, where our Gumbel head took its argmax and passed no gradient "
    "(docs/training.md).",
    "X3": "Reproduced: for every BSC policy the steps to the goal rise with the test P_e towards "
    "the 25-step limit; policies trained at a larger P_e start higher at P_e = 0 and rise less, "
    "and all meet at ≈ 22 steps at P_e = 0.5. Our PID minimum is 13.0 steps.",
    "X4": "As in the paper, the policies trained under more noise are less sensitive to it: from "
    "20 dB to 0 dB the steps rise by 3.6 (perfect-channel training), 2.3 (σ² = 0.3) and 1.4 "
    "(σ² = 1). Unlike the paper there is no failure cliff below 5.8 dB, and at 20 dB ours need "
    "15.2–16.1 steps (the paper ≈ 12.5; our PID needs 13.0): these are the X5 runs, 100k frames "
    "each. The 400k-frame X1 MADDPG policies need 13.7 steps (100% success) at 20 dB and 16.3 "
    "(86.7%) at 0 dB (`python experiments/channel_sweep.py X4_x1 --channel awgn --field snr_db "
    "--values 0,20 runs/X1/maddpg_s[0-4]`, `X4_x1.json`).",
    "X5": "As in the paper, the speakers trained under noise send more boundary values: "
    "84.6% of message elements beyond ±0.9 with the perfect channel, 93.4% at σ² = 0.3 "
    "(Welch over the 12 + 12 seeds p = 0.039) and 92.5% at σ² = 1 (p = 0.075). Our values are "
    "the final deterministic policies' messages on 1000 held-out episodes, not messages logged "
    "through training; even the perfect-channel speakers mostly saturate.",
    "X6": "Ours is above the paper's 79.3%: r_goal is paid once on arrival (the paper's per-step "
    "form let MADDPG farm it, docs/scenarios.md), and each group has its own OU process. MADDPG, "
    "IDDPG and MAPPO end level (93.4 / 94.6 / 94.6%, 5 seeds each), where the paper's DDPG "
    "reached 52.7%. Without communication (`maddpg_blocked`, messages zeroed, 5 seeds) the "
    "ships still reach 90.1% [85.3, 93.6] against 93.4% with messages (Welch over seeds "
    "p = 0.28): head-on 98.8 vs 100%, crossing 90.9 vs 94.6%, overtaking 80.8 vs 85.7%, "
    "collisions 8.7 vs 6.6%. A passing convention learned blind handles most encounters; the "
    "messages add ≈ 3 points, mostly in crossing and overtaking, not significant over 5 seeds "
    "— the paper found blind ships unable to learn.",
    "X8": "Success agrees with the paper (no significant difference). Travel: cooperative "
    "ships travel 0.7% less over the 5 + 5 training seeds (p = 0.77) and 1% less over the 9324 "
    "successful episodes (p = 1e-4, the paper's unit), where the paper reports 13% less; both "
    "modes sail within 9.5% of the straight line to the goal, so a 13% saving cannot arise "
    "here. Rudder (x8_rudder.py, mean over crossing and overtaking episodes): the give-way ship "
    "puts +42° (cooperative) or +31° (non-cooperative) of starboard rudder in the first step, "
    "then ≈ −10° (port) over steps 6–11 back towards its goal; the cooperative stand-on ship's "
    "mean rudder stays within −3° to +7°, the non-cooperative one holds 0 by construction.",
    "X9": "Our ships always manoeuvre (median course change 33–39° before the closest approach at "
    "every abs(R_a − R_b)): the learned convention turns early, so no bow-crossing threshold "
    "appears.",
    "X10": "As in the paper the norm is smallest near the meeting point and the slope on the "
    "distance to P is positive (weak: r = 0.09); unlike the paper the messages do not saturate "
    "after the meeting.",
    "X11": "Beyond the paper. Three ships reach 97.5% with 2.1% collisions at 600k frames (5 "
    "seeds, 90.5–100%); four need 1.5M frames and the best-evaluated policy (94.3%, 5 seeds; "
    "see Goals). Six ships, all converging on P from bearings about 60° apart, learned nothing "
    "in 1.5M frames (every training-time evaluation 0%, final 0% with 90.5% collisions); "
    "continued to 3M frames (one seed) the evaluations first leave 0% at 1.6M frames and peak "
    "at 39% (2.63M), whose policy scores 39.3% with 29.5% collisions on the final episodes, "
    "while the final 3M-frame policy scores 8.2% with 52.5% collisions. The frames needed grow "
    "faster than N: the training-time evaluations first reach 50% at a median 205k (N = 2), "
    "256k (N = 3) and 870k frames (N = 4), and not within 3M for N = 6.",
    "X12": "The speaker–listener protocol did not form within 300k frames (5 seeds: 9.0%, mean "
    "final distance 0.33 against the MADDPG paper's 0.133; training-time evaluations peaked at "
    "18.5%). 300k frames are a fifth of openai/maddpg's default 60 000 episodes × 25 steps; the "
    "defaults (σ = 0.5, navigation's learning rates) collapsed after 50k frames.",
}
PAPER_FINAL = {"X1": {"maddpg": 0.842, "maddpg_blocked": 0.05}, "X6": {"maddpg": 0.793}}


def _load(exp: str) -> list[dict] | None:
    path = RESULTS / f"{exp}.json"
    if not path.is_file():
        return None
    data = json.loads(path.read_text())
    return data.get("runs", [data])


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def summarise(runs: list[dict], key: str = "success_rate") -> dict[str, dict]:
    """Per run name: seeds, per-seed values, mean, IQM, interval, episodes per evaluation."""
    by_name: dict[str, list[dict]] = defaultdict(list)
    for r in runs:
        by_name[r["name"]].append(r)
    out = {}
    for name, rs in sorted(by_name.items()):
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


def _cell(s: dict) -> str:
    seeds = ", ".join(_pct(v) for v in s["values"])
    return (
        f"{_pct(s['mean'])} [{_pct(s['ci'][0])}, {_pct(s['ci'][1])}], IQM {_pct(s['iqm'])} "
        f"(seeds {', '.join(map(str, s['seeds']))}: {seeds}; {s['episodes']} episodes each)"
    )


def _figure(exp: str) -> str:
    return f"![{exp}](experiments/results/figures/{exp}.png)"


def _by_name(runs: list[dict], key: str = "success_rate") -> dict[str, list[float]]:
    out: dict[str, list[float]] = defaultdict(list)
    for r in runs:
        out[r["name"]].append(r["final"][key])
    return out


def _level(name: str, prefix: str) -> float | None:
    """The numeric level in a run name such as ``maddpg_bsc_pe0.1`` (prefix ``pe``)."""
    tail = name.rsplit("_", 1)[-1]
    return float(tail[len(prefix) :]) if tail.startswith(prefix) else None


def _levels(runs: list[dict], prefix: str, zero: str | None = None) -> dict[float, list[float]]:
    """Per-seed success by level; ``zero``: the run name that stands for level 0."""
    out: dict[float, list[float]] = {}
    for name, values in _by_name(runs).items():
        level = 0.0 if name == zero else _level(name, prefix)
        if level is not None:
            out[level] = values
    return out


def _level_text(by_level: dict[float, list[float]], symbol: str) -> str:
    parts = []
    for v, rates in sorted(by_level.items()):
        a = np.array(rates)
        ci = f" [{_pct(bootstrap_ci(a)[0])}, {_pct(bootstrap_ci(a)[1])}]" if len(a) > 1 else ""
        parts.append(f"{symbol} = {v:g}: {_pct(a.mean())}{ci} ({len(a)} seeds)")
    return "; ".join(parts)


def row_x2(runs: list[dict]) -> tuple[str, str]:
    bsc = _levels(runs, "pe")
    awgn = _levels(_load("X5") or [], "sig", zero="maddpg_perfect")
    episodes = runs[0]["final"]["episodes"]
    ours = f"BSC: {_level_text(bsc, 'P_e')}"
    if awgn:
        ours += f"<br>AWGN: {_level_text(awgn, 'σ²')}"
    ours += f" — {episodes} episodes per policy"
    panels = [("BSC P_e (training)", bsc)] + ([("AWGN σ² (training)", awgn)] if awgn else [])
    rates_vs_level(panels, FIGURES / "X2.png", "X2 (Fig. 3e): navigation success by training noise")
    return ours, _figure("X2")


def row_sweep(exp: str) -> tuple[str, str]:
    """Mean steps (and success) by test level, one entry per training channel."""
    data = json.loads((RESULTS / f"{exp}.json").read_text())
    groups: dict[str, list] = defaultdict(list)
    for r in data["runs"]:
        groups[trained_label(r["trained_channel"])].append(r["points"])
    parts = []
    for label, runs in sorted(groups.items()):
        values = [p["value"] for p in runs[0]]
        steps = np.array([[p["steps_mean"] for p in pts] for pts in runs]).mean(0)
        success = np.array([[p["success_rate"] for p in pts] for pts in runs]).mean(0)
        points = ", ".join(
            f"{v:g}: {a:.1f} ({_pct(b)})" for v, a, b in zip(values, steps, success, strict=True)
        )
        parts.append(f"**{label}** ({len(runs)} seeds): {points}")
    ours = f"mean steps (success) by test {data['field']}:<br>" + "<br>".join(parts)
    return ours + f" — {data['episodes']} episodes per point", _figure(exp)


def row_x5(data: dict) -> tuple[str, str]:
    parts = []
    for level in data["levels"]:
        ci = level["boundary_share_ci95"]
        ci = f" [{_pct(ci[0])}, {_pct(ci[1])}]" if ci else ""
        success = np.mean([s["success_rate"] for s in level["seeds"]])
        parts.append(
            f"**{level['name']}**: {_pct(level['boundary_share_mean'])}{ci} of message values "
            f"beyond ±{data['boundary']} ({len(level['seeds'])} seeds, success {_pct(success)})"
        )
    base = next((lv for lv in data["levels"] if lv["name"] == "maddpg_perfect"), None)
    if base is not None:
        a = [x["boundary_share"] for x in base["seeds"]]
        for level in data["levels"]:
            if level is not base:
                t = welch_t_test([x["boundary_share"] for x in level["seeds"]], a)
                parts.append(f"{level['name']} vs perfect: Welch over seeds p = {t['p']:.2g}")
    return "<br>".join(parts) + f" — {data['episodes']} episodes per policy", _figure("X5")


def row_x7(runs: list[dict]) -> tuple[str, str]:
    kinds = ("head_on", "crossing", "overtaking")
    ours = [
        [r["final"]["success_by_encounter"][k]["rate"] * 100 for r in runs if r["name"] == "maddpg"]
        for k in kinds
    ]
    grouped_bars(
        ["head-on", "crossing", "overtaking"],
        {"ours (MADDPG)": ours, "paper": [[79.8], [77.3], [83.4]]},
        FIGURES / "X7.png",
        "X7 (Fig. 4i): collision success by encounter",
        "success [%]",
    )
    text = ", ".join(f"{k} {np.mean(v):.1f}%" for k, v in zip(kinds, ours, strict=True))
    return f"{text} (MADDPG, {len(ours[0])} seeds, mean of per-seed rates)", _figure("X7")


def row_x8(runs: list[dict]) -> tuple[str, str]:
    coop = [r["final"] for r in (_load("X6") or []) if r["name"] == "maddpg"]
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
    a = np.mean([f["total_path_length_mean"] for f in coop])
    b = np.mean([f["total_path_length_mean"] for f in non])
    parts.append(f"cooperative travel {100 * (a / b - 1):+.1f}% against non-cooperative")
    rudder = RESULTS / "X8_rudder.json"
    figure = _figure("X8")
    if rudder.is_file():
        r = json.loads(rudder.read_text())
        t = r["travel_welch_over_episodes"]
        n = {
            m: sum(len(x["total_path_m"]) for x in r[m]) for m in ("cooperative", "non_cooperative")
        }
        ratio = {m: np.mean([x["path_over_straight"] for x in r[m]]) for m in n}
        parts.append(
            f"over successful episodes (the paper's unit; {n['cooperative']} vs "
            f"{n['non_cooperative']}): t = {t['t']:.2f}, p = {t['p']:.2g}; path / straight line "
            f"start→goal {ratio['cooperative']:.3f} cooperative, {ratio['non_cooperative']:.3f} "
            "non-cooperative"
        )
        figure += "<br>![X8 rudder](experiments/results/figures/X8_rudder.png)"
    grouped_bars(
        ["success [%]", "total travel / 2 [m]"],
        {
            "cooperative": [
                [f["success_rate"] * 100 for f in coop],
                [f["total_path_length_mean"] / 2 for f in coop],
            ],
            "non-cooperative": [
                [f["success_rate"] * 100 for f in non],
                [f["total_path_length_mean"] / 2 for f in non],
            ],
        },
        FIGURES / "X8.png",
        "X8 (Fig. 4j): per training seed",
        "",
    )
    return "; ".join(parts), figure


def row_x11(runs: list[dict]) -> tuple[str, str]:
    """Success and collisions by fleet size; per N the figure takes the longest-trained runs."""
    named = [("maddpg_n2", r["final"]) for r in (_load("X6") or []) if r["name"] == "maddpg"]
    named += [(r["name"], r["final"]) for r in runs]  # names maddpg_n<N>[_<variant>]
    # experiment.keep_best: the best-evaluated policy, scored on the final episodes; none was
    # selected where no training-time evaluation rose above 0% (best.pt is then the first one)
    named += [
        (f"{r['name']}_selected", dict(r["best"], frames=r["final"]["frames"]))
        for r in runs
        if "best" in r and r["best"]["selection_success_rate"] > 0
    ]
    by_name: dict[str, list[dict]] = defaultdict(list)
    for name, final in named:
        by_name[name].append(final)
    parts, best = [], {}
    for name, finals in sorted(by_name.items(), key=lambda kv: (kv[0].split("_")[1], kv[0])):
        n = int(name.split("_n")[1].split("_")[0])
        frames = finals[0]["frames"]
        how = "best-evaluated policies within " if name.endswith("_selected") else ""
        parts.append(
            f"N = {n} ({how}{frames / 1e3:.0f}k frames): success "
            f"{_pct(np.mean([f['success_rate'] for f in finals]))}, collisions "
            f"{_pct(np.mean([f['collision_rate'] for f in finals]))} ({len(finals)} seed(s))"
        )
        if not name.endswith("_selected") and (n not in best or frames > best[n][0]["frames"]):
            best[n] = finals
    selected = {
        int(name.split("_n")[1].split("_")[0]): fs
        for name, fs in by_name.items()
        if name.endswith("_selected")
    }
    panels = []
    for key, label in (("success_rate", "success"), ("collision_rate", "collision rate")):
        series = {"final policy": {n: [f[key] for f in fs] for n, fs in best.items()}}
        if selected:
            series["best-evaluated policy"] = {
                n: [f[key] for f in fs] for n, fs in selected.items()
            }
        panels.append((f"ships N: {label}", series))
    rates_vs_level(
        panels,
        FIGURES / "X11.png",
        "X11: collision avoidance with more ships (MADDPG; per N the longest-trained runs)",
        "rate [%]",
    )
    return "; ".join(parts), _figure("X11")


def row_x9(r: dict) -> str:
    turns = ", ".join(
        f"{b['dr_low']:.0f}–{b['dr_low'] + 5:.0f} m: {b['max_turn_deg_median']:.0f}°"
        for b in r["bins"]
        if b["episodes"] >= 20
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
            f"elements beyond ±0.9 in {_pct(r['saturated_after_meeting'])} of messages "
            f"after it ({r['episodes']} episodes)"
        )
    return "<br>".join(parts)


def row_generic(exp: str, fig: str, what: str, runs: list[dict]) -> tuple[str, str]:
    stats = summarise(runs)
    ours = "<br>".join(f"**{name}**: {_cell(s)}" for name, s in stats.items())
    by_name = _by_name(runs)
    if len(by_name.get("maddpg", [])) > 1 and len(by_name.get("maddpg_blocked", [])) > 1:
        t = welch_t_test(np.array(by_name["maddpg"]), np.array(by_name["maddpg_blocked"]))
        ours += f"<br>maddpg vs maddpg_blocked: Welch over seeds t = {t['t']:.2f}, p = {t['p']:.2g}"
    if not any(r["curve"] for r in runs):
        return ours, ""
    title = f"{exp} ({fig}): {what}"
    baseline = None
    calibration = RESULTS / "calibration.json"
    if exp == "X1" and calibration.is_file():  # the paper's PID line: a PID that is not told
        pid = json.loads(calibration.read_text())["navigation"]["pid_random_target"]
        baseline = ("PID heading for a random landmark", pid["success"]["rate"])
    path = learning_curves(runs, FIGURES / f"{exp}.png", title, PAPER_FINAL.get(exp), baseline)
    return ours, f"![{exp}]({path.relative_to(ROOT)})"


def rows() -> list[str]:
    lines = []
    for exp, (fig, what, paper, command) in EXPERIMENTS.items():
        source = "X6" if exp == "X7" else exp
        runs = _load(source)
        figure = ""
        if runs is None:
            ours = f"not run yet ({command})"
        elif exp == "X10":
            ours, figure = row_x10(runs), _figure(exp)
        elif exp == "X9":
            ours, figure = row_x9(json.loads((RESULTS / "X9.json").read_text())), _figure(exp)
        elif exp == "X5":
            messages = RESULTS / "X5_messages.json"
            if messages.is_file():
                ours, figure = row_x5(json.loads(messages.read_text()))
            else:
                ours = f"runs collected, messages not analysed yet ({command})"
        elif exp in ("X3", "X4"):
            ours, figure = row_sweep(exp)
        else:
            handler = {"X2": row_x2, "X7": row_x7, "X8": row_x8, "X11": row_x11}.get(exp)
            ours, figure = handler(runs) if handler else row_generic(exp, fig, what, runs)
        lines.append(f"| {exp} | {fig} | {what} | {ours} | {paper} | {figure} |")
    return lines


#: what limits a goal that is missed, and the experiment that shows it
GOAL_NOTES: dict[str, str] = {
    "Collision.": "Every failure is a collision (success + collision rate = 100%), so the ≤ 1% "
    "collision bar means ≥ 99% success. Where they happen: every overtaking collision comes "
    "after one ship has reached its goal, 82% in the step in which the second reaches its own, a "
    "median 29.9 m beyond P, where the sampler puts the two overtaking goals only 11.6 m apart "
    "on average (`experiments/collision_failures.py` on the 5 X6 seeds × 2000 episodes, "
    "`collision_failures.json`; docs/scenarios.md). Channel noise is not the limit: with a "
    "perfect channel seed 0 scores 95.1% with 4.9% collisions (AWGN 10 dB: 94.9%, 5.1%). "
    "Training budget is part of it: 1.2M frames instead of 600k lift seed 0 to 95.9% with 4.1% "
    "collisions and every encounter ≥ 92.3% (`goals.json`) — the success and per-encounter "
    "goals then hold on that run, the collision goal does not. Nor is it the oscillation that "
    "hid the four-ship result: the best-evaluated policy of the same 1.2M-frame run (97.5% of "
    "its 200 selection episodes, at 870k frames) also scores 95.9% with 4.1% collisions on the "
    "1000 final episodes (`maddpg_awgn_1200k_best`). Moving the goals apart shows how much of "
    "it is the end game: with the goals 50 m beyond P (`scenario.goal_distance=50`, overtaking "
    "goals ≈ 19 m apart, 5 seeds, `maddpg_goal50` in `goals.json`) success rises to 96.9%, "
    "overtaking to 94.8% (from 85.7%) and collisions fall to 2.8% (Welch over seeds against the "
    "defaults p = 0.064); every encounter is ≥ 90% in every seed, but collisions stay above 1% "
    "(best seed 1.3%), now split between crossing and overtaking.",
    "Four ships.": "Met by the best-evaluated policies, not by the final ones: the 1.5M-frame "
    "runs oscillate (seed 0's training-time evaluations swing between 76% and 99% over its last "
    "400k frames) and end on policies of 71.6–94.3% (mean 82.8%, 5 seeds); "
    "`experiment.keep_best` keeps each run's best-evaluated policy, 94.3% [90.5, 98.3] on the "
    "1000 held-out final episodes (88.3–99.5%; 4 of 5 seeds ≥ 90%). The 600k-frame run reached "
    "55.2% (its learning curve was still rising). With N > 2 the sampler spreads the ships in "
    "bearing around P, so there is no overtaking end game.",
    "Travel.": "Both modes sail close to the least possible travel: the path of a successful "
    "ship is 1.085 (cooperative) and 1.095 (non-cooperative) times the straight line from its "
    "start to its goal (`experiments/x8_rudder.py`), so no policy could be 13% shorter than our "
    "non-cooperative one. The 1% that cooperation saves is significant over the 9324 successful "
    "episodes (the paper's test) but not over the 5 + 5 training seeds.",
}


def _moves_goals(run: dict) -> bool:
    """A run trained on another geometry: goals moved by ``scenario.goal_distance``."""
    return any(o.startswith("scenario.goal_distance=") for o in run["overrides"])


def _finals(exp: str, name: str) -> list[dict]:
    return [r["final"] for r in (_load(exp) or []) if r["name"] == name]


def goal_rows() -> list[str]:
    """The issue's goals past the paper: met or not, the best measured value, what limits it."""
    lines = ["| goal | measured | met |", "|---|---|---|"]

    def add(goal: str, measured: str, met: bool | str) -> None:
        """``met``: True, False, or a qualified yes (e.g. "over episodes only")."""
        verdict = met if isinstance(met, str) else ("yes" if met else "**no**")
        lines.append(f"| {goal} | {measured} | {verdict} |")

    nav = [f["success_rate"] for f in _finals("X1", "maddpg")]
    if nav:
        add(
            "navigation MADDPG success ≥ 95%",
            f"{_pct(np.mean(nav))} mean over {len(nav)} seeds (X1)",
            np.mean(nav) >= 0.95,
        )
    runs = [("X6", r) for r in (_load("X6") or []) if r["name"] == "maddpg"]
    # the default geometry only: runs that move the goals (goal_distance) test what limits it
    runs += [("goals", r) for r in (_load("goals") or []) if not _moves_goals(r)]
    if runs:

        def worst(f: dict) -> float:
            return min(v["rate"] for v in f["success_by_encounter"].values())

        def met(f: dict) -> bool:
            return f["success_rate"] >= 0.95 and f["collision_rate"] <= 0.01 and worst(f) >= 0.9

        defaults = [r["final"] for exp, r in runs if exp == "X6"]
        exp, best = max(runs, key=lambda er: er[1]["final"]["success_rate"])
        f = best["final"]
        measured = (
            f"defaults, mean of {len(defaults)} seeds: success "
            f"{_pct(np.mean([d['success_rate'] for d in defaults]))}, collisions "
            f"{_pct(np.mean([d['collision_rate'] for d in defaults]))}, worst encounter "
            f"{_pct(np.mean([worst(d) for d in defaults]))}; best run ({exp} {best['name']} seed "
            f"{best['seed']}): {_pct(f['success_rate'])}, collisions {_pct(f['collision_rate'])}, "
            f"worst encounter {_pct(worst(f))}"
        )
        moved = [r for r in (_load("goals") or []) if _moves_goals(r)]
        if moved:
            fs = [r["final"] for r in moved]
            override = next(o for o in moved[0]["overrides"] if "goal_distance" in o)
            measured += (
                f"; another geometry, goals moved apart (`{override}`, {len(fs)} seeds): success "
                f"{_pct(np.mean([x['success_rate'] for x in fs]))}, collisions "
                f"{_pct(np.mean([x['collision_rate'] for x in fs]))}, worst encounter "
                f"{_pct(np.mean([worst(x) for x in fs]))}"
            )
        add(
            "collision MADDPG success ≥ 95%, collisions ≤ 1%, ≥ 90% in every encounter",
            measured,
            all(met(d) for d in defaults),
        )
    coop = _finals("X6", "maddpg")
    non = [r["final"] for r in (_load("X8") or [])]
    if len(coop) > 1 and len(non) > 1:
        a = np.array([f["total_path_length_mean"] for f in coop])
        b = np.array([f["total_path_length_mean"] for f in non])
        t = welch_t_test(a, b)
        measured = f"{100 * (a.mean() / b.mean() - 1):+.1f}%: Welch over seeds p = {t['p']:.2g}"
        met = bool(a.mean() < b.mean() and t["p"] < 0.05)
        rudder = RESULTS / "X8_rudder.json"
        if rudder.is_file():
            te = json.loads(rudder.read_text())["travel_welch_over_episodes"]
            measured += f", over episodes (the paper's test) p = {te['p']:.2g} (X8)"
            met = f"over episodes{' and seeds' if met else ' only'}" if te["p"] < 0.05 else met
        add(
            "cooperative total travel significantly shorter than non-cooperative (p < 0.05)",
            measured,
            met,
        )
    four = [r for r in (_load("X11") or []) if r["name"].startswith("maddpg_n4")]
    if four:
        longest = max(r["final"]["frames"] for r in four)
        finals = [r["final"]["success_rate"] for r in four if r["final"]["frames"] == longest]
        measured = (
            f"final policies ({longest / 1e3:.0f}k frames, {len(finals)} seeds): "
            f"{_pct(np.mean(finals))} ({', '.join(_pct(v) for v in finals)})"
        )
        met = np.mean(finals) >= 0.9
        selected = [r for r in four if "best" in r]
        if selected:
            sel = np.array([r["best"]["success_rate"] for r in selected])
            coll = np.mean([r["best"]["collision_rate"] for r in selected])
            lo, hi = bootstrap_ci(sel) if len(sel) > 1 else selected[0]["best"]["success_ci95"]
            chosen = ", ".join(f"{r['best']['frames'] / 1e3:.0f}k" for r in selected)
            measured += (
                f"; best-evaluated policies (`experiment.keep_best`, chosen on the "
                f"training-time evaluations at {chosen} frames) on "
                f"the {selected[0]['best']['episodes']} final episodes, {len(sel)} seeds: "
                f"{_pct(sel.mean())} [{_pct(lo)}, {_pct(hi)}] "
                f"({', '.join(_pct(v) for v in sel)}), collisions {_pct(coll)}"
            )
            met = met or sel.mean() >= 0.9
        add("4 ships success ≥ 90%", measured + " (X11)", met)
    return lines + [""] + [f"- **{k}** {v}" for k, v in GOAL_NOTES.items()]


def main() -> int:
    text = [
        "# Results",
        "",
        "Regenerated by `python experiments/make_results.py` from `experiments/results/*.json`;"
        " runs by `experiments/seeds.py` on the defaults, evaluated by the deterministic policy on"
        " held-out seeds. Means over training seeds with 95% bootstrap intervals and the IQM; a"
        " single seed shows its Wilson interval over the evaluation episodes. Where ours differs"
        " from the paper, docs/training.md gives the measured reason.",
        "",
        "| id | paper | experiment | ours | paper's value | figure |",
        "|---|---|---|---|---|---|",
        *rows(),
        "",
        "## Goals past the paper",
        "",
        *goal_rows(),
        "",
        "## Where ours differs",
        "",
        *[f"- **{exp}.** {text}" for exp, text in NOTES.items()],
        "",
        "## Commands behind each row",
        "",
        *[f"- **{exp}.** `{command}`" for exp, (*_, command) in EXPERIMENTS.items()],
        "- **Goals.** `python experiments/seeds.py goals --scenario collision --channel perfect "
        "--seeds 0` and `... --channel awgn --tag 1200k --set experiment.frames=1200000` (and "
        "`1200k_best` with `experiment.keep_best=true`); `... --tag goal50 --set "
        "scenario.goal_distance=50 --seeds 0-4`; `python experiments/collision_failures.py"
        " runs/X6/maddpg_s{0..4}`",
        "",
    ]
    (ROOT / "RESULTS.md").write_text("\n".join(text))
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
