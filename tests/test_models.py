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
