"""The numbers of RESULTS.md's notes on where ours differs from the paper, one builder a note."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from results_data import (
    GOALS,
    MIN_BIN_EPISODES,
    TRAIN_SPEED,
    by_name,
    encounters,
    finals,
    first_reached,
    levels,
    mean,
    override,
    pct,
    read,
    ships,
    summarise,
)
from results_tables import blocked_welch, rudder, sweep, travel, x5_welch

from marine_rl.analysis.stats import welch_t_test

#: a mean give-way rudder below this [deg] counts as turning back to port (X8)
PORT_DEG = -5.0
#: the training-time evaluation success whose first crossing X11 compares across fleet sizes
REACH = 0.5
#: the evaluation success whose first crossing the issue asks of the VMAS twin (X12)
TWIN_REACH = 0.8


def _runs(exp: str) -> list[dict]:
    return read(exp)["runs"]


def _frames_set(exp: str) -> float:
    """The training budget the command line of an experiment's first run set."""
    return float(override(_runs(exp)[0], "experiment.frames"))


def _calibration() -> dict:
    """The navigation calibration: the PIDs' scores and the episode limit."""
    return read("calibration")["navigation"]


def _chain(by_level: dict[float, list[float]]) -> tuple[str, str]:
    """Mean success by level as ``a → b → …``, and the levels as ``0, 0.1, …``."""
    ordered = sorted(by_level.items())
    return (
        " → ".join(pct(np.mean(v)) for _, v in ordered),
        ", ".join(f"{v:g}" for v, _ in ordered),
    )


def x1() -> SimpleNamespace:
    runs = _runs("X1")
    named = by_name(runs)
    first = {n: 1 - mean(finals(runs, n), "wrong_landmark_first_rate") for n in named}
    with_channel = [v for n, v in first.items() if n != "maddpg_blocked"]
    nav = _calibration()
    return SimpleNamespace(
        mean={n: np.mean(v) for n, v in named.items()},
        seeds={n: len(v) for n, v in named.items()},
        first=first["maddpg_blocked"],
        chance=nav["pid_random_target"]["chance_1_over_M"],
        channel_lo=min(with_channel),
        channel_hi=max(with_channel),
        max_steps=nav["max_steps"],
        # seed 1 trained before the logit penalty (the run behind docs/training.md's 47%)
        frozen=read("training/navigation_maddpg_seed1")["success_rate"],
    )


def x2() -> SimpleNamespace:
    bsc = levels(_runs("X2"), "pe")
    awgn = levels(_runs("X5"), "sig", zero="maddpg_perfect")
    low = min(bsc)
    speed = json.loads(TRAIN_SPEED.read_text())
    nav = next(r for r in speed["runs"] if r["scenario"] == "navigation")
    (bsc_text, bsc_levels), (awgn_text, awgn_levels) = _chain(bsc), _chain(awgn)
    return SimpleNamespace(
        bsc=bsc_text,
        bsc_levels=bsc_levels,
        bsc_seeds=len(bsc[low]),
        awgn=awgn_text,
        awgn_levels=awgn_levels,
        awgn_seeds=len(awgn[min(awgn)]),
        low=low,
        low_lo=min(bsc[low]),
        low_hi=max(bsc[low]),
        frames=_frames_set("X2"),
        pass_frames=nav["thresholds"][str(GOALS["navigation"])]["frames"],
    )


def x3() -> SimpleNamespace:
    groups = sweep(read("X3")).values()
    values = next(iter(groups))["values"]
    nav = _calibration()
    return SimpleNamespace(
        first=values[0],
        last=values[-1],
        meet=np.mean([g["steps"][-1] for g in groups]),
        max_steps=nav["max_steps"],
        pid=nav["pid_true_target"]["mean_steps_to_goal"],
    )


def x4() -> SimpleNamespace:
    groups = sweep(read("X4"))
    x1_sweep = next(iter(sweep(read("X4_x1")).values()))
    at_high = [g["steps"][-1] for g in groups.values()]
    values = next(iter(groups.values()))["values"]
    return SimpleNamespace(
        low=values[0],
        high=values[-1],
        # the rise between the steps as the table shows them (one decimal)
        rise={
            label.removeprefix("trained "): round(g["steps"][0], 1) - round(g["steps"][-1], 1)
            for label, g in groups.items()
        },
        high_lo=min(at_high),
        high_hi=max(at_high),
        pid=_calibration()["pid_true_target"]["mean_steps_to_goal"],
        frames=_frames_set("X5"),
        x1_frames=finals(_runs("X1"), "maddpg")[0]["frames"],
        x1_low_steps=x1_sweep["steps"][0],
        x1_low_success=x1_sweep["success"][0],
        x1_high_steps=x1_sweep["steps"][-1],
        x1_high_success=x1_sweep["success"][-1],
    )


def x5() -> SimpleNamespace:
    data = read("X5_messages")
    return SimpleNamespace(
        share={lv["name"]: lv["boundary_share_mean"] for lv in data["levels"]},
        seeds={lv["name"]: len(lv["seeds"]) for lv in data["levels"]},
        p={name: t["p"] for name, t in x5_welch(data).items()},
        boundary=data["boundary"],
        episodes=data["episodes"],
    )


def x6() -> SimpleNamespace:
    runs = _runs("X6")
    stats = summarise(runs)

    def arm(name: str) -> dict[str, float]:
        fs = finals(runs, name)
        return dict(encounters(fs), collisions=mean(fs, "collision_rate"))

    return SimpleNamespace(
        mean={n: s["mean"] for n, s in stats.items()},
        seeds={n: len(s["values"]) for n, s in stats.items()},
        blocked_ci=stats["maddpg_blocked"]["ci"],
        p=blocked_welch(runs)["p"],
        gain=stats["maddpg"]["mean"] - stats["maddpg_blocked"]["mean"],
        blocked=arm("maddpg_blocked"),
        maddpg=arm("maddpg"),
    )


def _profile(policies: list[dict], key: str) -> np.ndarray:
    """The mean over policies of a per-step rudder profile, over the steps all of them have."""
    steps = min(len(p[key]) for p in policies)
    return np.mean([p[key][:steps] for p in policies], 0)


def x8() -> SimpleNamespace:
    """Travel over seeds and episodes (X8 and the travel goal), and the rudder profiles."""
    coop, non = finals(_runs("X6"), "maddpg"), [r["final"] for r in _runs("X8")]
    over_seeds, data = travel(coop, non), read("X8_rudder")
    episodes = rudder(data)
    modes = ("cooperative", "non_cooperative")
    give_way = {m: _profile(data[m], "give_way_rudder_deg") for m in modes}
    steps = min(len(v) for v in give_way.values())
    both = np.mean([v[:steps] for v in give_way.values()], 0)
    port = np.flatnonzero(both < PORT_DEG)  # the steps back to port; the note gives their median
    stand_on = _profile(data["cooperative"], "stand_on_rudder_deg")
    return SimpleNamespace(
        seeds_coop=len(coop),
        seeds_non=len(non),
        saving=-over_seeds["change"],
        p=over_seeds["welch"]["p"],
        episodes=sum(episodes["episodes"].values()),
        saving_episodes=1 - episodes["total"]["cooperative"] / episodes["total"]["non_cooperative"],
        p_episodes=data["travel_welch_over_episodes"]["p"],
        ratio=episodes["ratio"],
        detour=max(episodes["ratio"].values()) - 1,
        first={m: v[1] for m, v in give_way.items()},  # step 0 is the reset, before any rudder
        port=np.median(both[port]),
        port_from=port[0],
        port_to=port[-1],
        stand_on_lo=stand_on.min(),
        stand_on_hi=stand_on.max(),
    )


def x9() -> SimpleNamespace:
    turns = [
        b["max_turn_deg_median"] for b in read("X9")["bins"] if b["episodes"] >= MIN_BIN_EPISODES
    ]
    return SimpleNamespace(lo=min(turns), hi=max(turns))


def x10() -> SimpleNamespace:
    return SimpleNamespace(r=_runs("X10")[0]["regression_before_meeting"]["r"])


def _first(runs: list[dict], reached: Callable[[float], bool]) -> list[float]:
    """Of the runs whose training-time evaluations get there: the frames of the first that does."""
    out = [first_reached(r, reached) for r in runs]
    return [r["curve"][i][0] for r, i in zip(runs, out, strict=True) if i is not None]


def _fleet(runs: list[dict]) -> SimpleNamespace:
    """One X11 run name: its budget, final and best-evaluated scores, and its learning curves."""
    fs = [r["final"] for r in runs]
    peak_frames, peak = max((p for r in runs for p in r["curve"]), key=lambda p: p[1])
    best = [r["best"] for r in runs if "best" in r]
    return SimpleNamespace(
        frames=fs[0]["frames"],
        seeds=len(fs),
        success=mean(fs, "success_rate"),
        collisions=mean(fs, "collision_rate"),
        lo=min(f["success_rate"] for f in fs),
        hi=max(f["success_rate"] for f in fs),
        peak=peak,
        peak_frames=peak_frames,
        first=min(_first(runs, lambda s: s > 0), default=None),
        best=mean(best, "success_rate") if best else None,
        best_collisions=mean(best, "collision_rate") if best else None,
        spacing=360 / ships(runs[0]["name"]),
    )


def x11() -> SimpleNamespace:
    """Per fleet size N the run names by budget; the frames to first reach ``REACH`` by N."""
    grouped: dict[str, list[dict]] = defaultdict(list)
    for r in _runs("X11"):
        grouped[r["name"]].append(r)
    by_n: dict[int, list[list[dict]]] = defaultdict(list)  # shortest-trained first
    for name, rs in sorted(grouped.items(), key=lambda kv: kv[1][0]["final"]["frames"]):
        by_n[ships(name)].append(rs)
    longest = {2: [r for r in _runs("X6") if r["name"] == "maddpg"]}
    longest |= {n: groups[-1] for n, groups in by_n.items()}
    reach = {n: _first(rs, lambda s: s >= REACH) for n, rs in longest.items()}
    return SimpleNamespace(
        n3=_fleet(by_n[3][-1]),
        n4=_fleet(by_n[4][-1]),
        n6=_fleet(by_n[6][0]),
        n6_long=_fleet(by_n[6][-1]),
        reach={n: np.median(frames) for n, frames in reach.items() if frames},
        level=REACH,
    )


def _reached(runs: list[dict], level: float) -> str:
    """When the runs' training-time evaluations first reach ``level``, per seed: frames, and
    the wall clock where the run's file has it (``curve_seconds``)."""
    out = []
    for r in runs:
        i = first_reached(r, lambda s: s >= level)
        if i is None:
            out.append("not reached")
            continue
        seconds = r.get("curve_seconds")
        clock = f" ({seconds[i] / 60:.1f} min)" if seconds else ""
        out.append(f"{r['curve'][i][0] / 1e3:.0f}k frames{clock}")
    return ", ".join(out)


def _is_code(words_by_goal: list[list[int]]) -> bool:
    """Whether a speaker said one word per goal, a different one for each, in every step."""
    said = [[w for w, n in enumerate(row) if n] for row in words_by_goal]
    return all(len(w) == 1 for w in said) and len({w[0] for w in said}) == len(said)


def _words(diagnosed: dict) -> int:
    """How many different words a diagnosed speaker used over all goals."""
    counts = diagnosed["words_by_goal"]
    return sum(any(row[w] for row in counts) for w in range(len(counts[0])))


def _carried(runs: list[dict], name: str, baseline: str, level: float) -> SimpleNamespace:
    """One carry-back variant against its baseline (5 seeds each): mean final success, the
    median frames at which the training-time evaluations first reach
    ``level``, Welch's p over seeds."""
    fs, base = finals(runs, name), finals(runs, baseline)
    first = [
        next((f for f, v in r["curve"] if v >= level), np.inf) for r in runs if r["name"] == name
    ]
    return SimpleNamespace(
        seeds=len(fs),
        success=mean(fs, "success_rate"),
        rates=", ".join(pct(f["success_rate"]) for f in fs),
        to_level=float(np.median(first)),
        p=welch_t_test([f["success_rate"] for f in fs], [f["success_rate"] for f in base])["p"]
        if name != baseline
        else None,
    )


def x12_carryback() -> SimpleNamespace:
    """The X12 fixes tried on collision (n-step targets, the short buffer; 600k frames) and on
    navigation over BSC P_e = 0.2 (n-step targets; 100k frames), 5 seeds each."""
    runs = _runs("X12_carryback")
    collision = {
        n: _carried(runs, n, "maddpg", 0.9) for n in ("maddpg", "maddpg_n5", "maddpg_buf200k")
    }
    navigation = {
        n: _carried(runs, n, "maddpg_bsc_pe0.2", 0.5)
        for n in ("maddpg_bsc_pe0.2", "maddpg_bsc_pe0.2_n5")
    }
    return SimpleNamespace(collision=collision, navigation=navigation)


def x12() -> SimpleNamespace:
    """Ours (one-hot MADDPG), the reference preset and the earlier continuous runs on mpe2;
    the twin's one-hot runs; the diagnosis (what the speakers say, the oracles' ceilings)."""
    runs = _runs("X12")

    def group(name: str) -> SimpleNamespace:
        fs = finals(runs, name)
        curves = [r["curve"] for r in runs if r["name"] == name]
        return SimpleNamespace(
            seeds=len(fs),
            frames=fs[0]["frames"],
            success=mean(fs, "success_rate"),
            distance=mean(fs, "final_distance_mean"),
            rates=", ".join(pct(f["success_rate"]) for f in fs),
            best=max(f["success_rate"] for f in fs),
            peak=max(s for c in curves for _, s in c),
        )

    twin_runs = read("X12_vmas")["runs"]
    nstep = ("maddpg_onehot_nstep5", "maddpg_onehot_nstep5_signalling")
    twin_names = (
        "maddpg_onehot",
        "mappo",
        "mappo_envs32",
        "ippo",
        *nstep,
        "maddpg_comm",
        "maddpg_comm_iddpg",
    )
    twin = {name: finals(twin_runs, name) for name in twin_names}
    diagnosis = read("X12_diagnosis")
    coded: dict[str, list[bool]] = defaultdict(list)  # per run name, per seed
    for d in diagnosis["runs"]:
        coded[Path(d["policy"]).name.rsplit("_s", 1)[0]].append(_is_code(d["words_by_goal"]))
    transcribed = [r for r in read("X12_reference")["runs"] if r["physics"] == "mpe2"]
    sampled = [r["final"]["sample"] for r in transcribed]
    measured = [(r["seed"], r["final"]["sample"]) for r in transcribed]
    measured = [(seed, f) for seed, f in measured if "openai_episode_reward" in f]
    return SimpleNamespace(
        transcription=SimpleNamespace(
            seeds=len(sampled),
            success=mean(sampled, "reach"),
            distance=mean(sampled, "final_distance"),
            rates=", ".join(pct(f["reach"]) for f in sampled),
            measured=", ".join(str(seed) for seed, _ in measured),
            nearest=", ".join(pct(f["nearest_is_goal"]) for _, f in measured),
            rewards=", ".join(
                f"{f['openai_episode_reward']:.0f}".replace("-", "−") for _, f in measured
            ),
        ),
        onehot=group("maddpg_onehot"),
        nstep=group("maddpg_onehot_nstep5_signalling"),
        comm=group("maddpg_comm"),
        comm_iddpg=group("maddpg_comm_iddpg"),
        comm_to_80=_reached([r for r in runs if r["name"] == "maddpg_comm"], TWIN_REACH),
        signalling=group("maddpg_onehot_signalling"),
        reference=group("maddpg_reference"),
        mappo=group("mappo"),
        mappo_openai=group("mappo_openai"),
        mappo_openai_envs64=group("mappo_openai_envs64"),
        mappo_envs64=group("mappo_envs64"),
        transfer={r["policy"]: SimpleNamespace(**r) for r in read("X12_transfer")["runs"]},
        ippo=group("ippo"),
        continuous=group("maddpg_lr5e-4"),
        twin={
            name: SimpleNamespace(
                seeds=len(fs),
                success=mean(fs, "success_rate"),
                distance=mean(fs, "final_distance_mean"),
                rates=", ".join(pct(f["success_rate"]) for f in fs),
                to_80=_reached([r for r in twin_runs if r["name"] == name], TWIN_REACH),
            )
            for name, fs in twin.items()
        },
        diagnosed={d["policy"]: SimpleNamespace(**d, words=_words(d)) for d in diagnosis["runs"]},
        coded={name: sum(seeds) for name, seeds in coded.items()},
        coded_of={name: len(seeds) for name, seeds in coded.items()},
        oracle_one_hot=SimpleNamespace(**diagnosis["oracle_one_hot"]),
        oracle_fractional=SimpleNamespace(**diagnosis["oracle_fractional"]),
    )
