"""The figures RESULTS.md links, drawn from the numbers its rows compute."""

from __future__ import annotations

from results_data import FIGURES, LOWE, PAPER, RESULTS, read

from marine_rl.analysis.plots import grouped_bars, learning_curves, rates_vs_level

ENCOUNTERS = ("head_on", "crossing", "overtaking")
#: the paper's final success per run name, drawn as dashed lines on the learning curves (X12:
#: Lowe et al.'s MADDPG and DDPG)
PAPER_FINAL = {
    "X1": {"maddpg": PAPER["x1_maddpg"], "maddpg_blocked": PAPER["x1_blocked"]},
    "X6": {"maddpg": PAPER["x6_maddpg"]},
    "X12": {"maddpg_comm": LOWE["reach"], "maddpg_comm_iddpg": LOWE["ddpg_reach"]},
}


def link(exp: str, name: str | None = None) -> str:
    """The Markdown image of ``figures/<name>.png`` (``name`` defaults to ``exp``)."""
    return f"![{exp}](experiments/results/figures/{name or exp}.png)"


def learning(exp: str, title: str, runs: list[dict]) -> str:
    """Learning curves of an experiment's runs; X1 also gets the paper's uninformed PID line."""
    baseline = None
    if exp == "X1" and (RESULTS / "calibration.json").is_file():
        pid = read("calibration")["navigation"]["pid_random_target"]
        baseline = ("PID heading for a random landmark", pid["success"]["rate"])
    learning_curves(runs, FIGURES / f"{exp}.png", title, PAPER_FINAL.get(exp), baseline)
    return link(exp)


def x2(bsc: dict[float, list[float]], awgn: dict[float, list[float]]) -> str:
    panels = [("BSC P_e (training)", bsc)] + ([("AWGN σ² (training)", awgn)] if awgn else [])
    rates_vs_level(panels, FIGURES / "X2.png", "X2 (Fig. 3e): navigation success by training noise")
    return link("X2")


def x7(ours: list[list[float]]) -> str:
    """``ours``: per encounter type, the per-seed success [%]."""
    grouped_bars(
        ["head-on", "crossing", "overtaking"],
        {"ours (MADDPG)": ours, "paper": [[100 * PAPER[f"x7_{k}"]] for k in ENCOUNTERS]},
        FIGURES / "X7.png",
        "X7 (Fig. 4i): collision success by encounter",
        "success [%]",
    )
    return link("X7")


def x8(coop: list[dict], non: list[dict]) -> str:
    """Success and travel per training seed, cooperative vs non-cooperative."""
    grouped_bars(
        ["success [%]", "total travel / 2 [m]"],
        {
            label: [
                [f["success_rate"] * 100 for f in arm],
                [f["total_path_length_mean"] / 2 for f in arm],
            ]
            for label, arm in (("cooperative", coop), ("non-cooperative", non))
        },
        FIGURES / "X8.png",
        "X8 (Fig. 4j): per training seed",
        "",
    )
    return link("X8")


def x11(final: dict[int, list[dict]], selected: dict[int, list[dict]]) -> str:
    """Success and collisions by fleet size: the final and the best-evaluated policies."""
    panels = []
    for key, label in (("success_rate", "success"), ("collision_rate", "collision rate")):
        series = {"final policy": {n: [f[key] for f in fs] for n, fs in final.items()}}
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
    return link("X11")
