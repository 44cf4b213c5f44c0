"""The shipped pretrained policies (models/) load and still score what their eval.json says."""

import json
from pathlib import Path

import pytest

from marine_rl.evaluate import main as evaluate_main

MODELS = sorted(
    p for p in (Path(__file__).resolve().parent.parent / "models").iterdir() if p.is_dir()
)


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_pretrained_policy_loads_and_scores(model, tmp_path, capsys, monkeypatch):
    # 100 fresh episodes: the binomial sd is ≤ 0.05, so p - 0.15 is 3 sd below any true rate p
    monkeypatch.chdir(tmp_path)  # Hydra's own run dir (outputs/evaluate/…) lands here
    expected = json.loads((model / "eval.json").read_text())["success_rate"]
    before = sorted(p.name for p in model.iterdir())
    out = tmp_path / "evaluation"
    # a shipped model is found by its name
    args = [model.name, "episodes=100", "seed=777", "tag=test", f"output_dir={out}"]
    assert evaluate_main(args) == 0
    assert sorted(p.name for p in model.iterdir()) == before  # nothing written into the model
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert json.loads((out / "eval_test.json").read_text()) == printed
    assert (out / "eval_test_marl_eval.json").is_file()
    assert printed["episodes"] == 100 and printed["seed"] == 777
    assert printed["success_rate"] >= expected - 0.15


def test_a_two_ship_policy_on_the_imazu_file(tmp_path, capsys, monkeypatch):
    """``scenario.file=imazu``: the per-case table, then the JSON with every case (the 3- and
    4-ship cases skipped for a two-ship policy), and the cases' figure."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "imazu"
    args = ["collision_maddpg", "scenario.file=imazu", "render=true", f"output_dir={out}"]
    assert evaluate_main(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert summary == json.loads((out / "eval_imazu.json").read_text())
    assert [r["case"] for r in summary["cases"]] == [str(i) for i in range(1, 23)]
    evaluated = [r for r in summary["cases"] if "skipped" not in r]
    assert [r["case"] for r in evaluated] == ["1", "2", "3", "4"]
    assert summary["cases_evaluated"] == 4 and summary["cases_total"] == 22
    assert summary["cases_passed"] == sum(r["passed"] for r in evaluated)
    for row in evaluated:  # a case passes only with its closest approach outside 2 L
        assert row["passed"] <= (row["closest_approach_L"] >= summary["safe_distance_L"])
        assert row["episodes"] == 1
        assert row["path_overhead"] is None or row["path_overhead"] > 0
    assert any(line.split()[:1] == ["3"] for line in lines)  # the table precedes the JSON
    assert (out / "cases_imazu.png").stat().st_size > 10_000


def test_the_safety_filter_is_reported_apart_from_the_policy(tmp_path, capsys, monkeypatch):
    """``safety=rudder``: the JSON carries the filter's settings and the share of ship-steps
    it steered, under its own file name (the shipped model was trained over AWGN); also per
    case on a scenario file (the fleet policy on the Imazu cases)."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "safety"
    base = ["collision_maddpg", "episodes=100", "seed=777", f"output_dir={out}"]
    assert evaluate_main([*base, "safety=rudder", "safety_horizon=30"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary == json.loads((out / "eval_awgn_rudder.json").read_text())
    safety = summary["safety"]
    assert (safety["filter"], safety["distance_L"], safety["horizon_s"]) == ("rudder", 2.0, 30)
    assert 0.0 < safety["override_share"] < 0.5
    assert evaluate_main(base) == 0
    assert "safety" not in json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (out / "eval_awgn.json").is_file()
    fleet = ["collision_maddpg_fleet", "scenario.file=imazu", "safety=rudder"]
    assert evaluate_main([*fleet, f"output_dir={out}"]) == 0
    cases = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert cases == json.loads((out / "eval_imazu_rudder.json").read_text())
    assert 0.0 < cases["safety"]["override_share"] < 1.0


@pytest.mark.parametrize(
    ("option", "needle"),
    [
        ("scenario.name=navigation", "scenario.name='navigation'"),
        ("scenario.safe_distance=-1", "scenario.safe_distance=-1"),
        ("scenario.file=no_such_file", "scenario.file='no_such_file'"),
    ],
)
def test_bad_scenario_changes_fail_in_one_line(option, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert evaluate_main(["collision_maddpg", option, f"output_dir={tmp_path / 'x'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
