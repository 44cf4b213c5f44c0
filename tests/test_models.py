"""The shipped pretrained policies (models/) load and still score what their eval.json says."""

import json
from pathlib import Path

import pytest

from marine_rl.evaluate import main as evaluate_main

MODELS = sorted(
    p for p in (Path(__file__).resolve().parent.parent / "models").iterdir() if p.is_dir()
)


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_pretrained_policy_loads_and_scores(model, tmp_path, capsys):
    # 100 fresh episodes: the binomial sd is ≤ 0.05, so p - 0.15 is 3 sd below any true rate p
    expected = json.loads((model / "eval.json").read_text())["success_rate"]
    assert evaluate_main([str(model), "episodes=100", "seed=777", "tag=test"]) == 0
    (model / "eval_test.json").unlink()
    got = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["success_rate"]
    assert got >= expected - 0.15
