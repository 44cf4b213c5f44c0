"""Several runs from one command line: Hydra launchers for train, channel sweeps for evaluate."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

MODELS = Path(__file__).resolve().parents[1] / "models"
PID_SWEEP = ["marine_rl.train", "-m", "+scenario=navigation", "+algo=pid", "+experiment=smoke"]


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize("launcher", ["submitit_local", "local"])
def test_train_sweep_runs_every_job_with_the_launcher(tmp_path, launcher):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    out = run(
        [
            *PID_SWEEP,
            "seed=0,1",
            f"hydra/launcher={launcher}",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
        ],
        tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    runs = sorted((tmp_path / "sweep").glob("navigation_pid_seed*/eval.json"))
    assert [p.parent.name.rsplit("_", 1)[0] for p in runs] == [
        "navigation_pid_seed0",
        "navigation_pid_seed1",
    ]
    assert all(json.loads(p.read_text())["episodes"] == 32 for p in runs)


def test_evaluate_sweeps_a_channel_and_writes_outside_the_model(tmp_path):
    model = MODELS / "navigation_maddpg_bsc"
    before = sorted(p.name for p in model.iterdir())
    out = run(
        [
            "marine_rl.evaluate",
            str(model),
            "-m",
            "episodes=100",
            "+channel=bsc",
            "channel.p_e=0,0.5",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
        ],
        tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert sorted(p.name for p in model.iterdir()) == before
    clean, noisy = (
        json.loads((tmp_path / "sweep" / j / "eval_bsc.json").read_text()) for j in "01"
    )
    assert clean["episodes"] == noisy["episodes"] == 100
    assert clean["success_rate"] > noisy["success_rate"]  # P_e = 0.5 carries no information
    marl = json.loads((tmp_path / "sweep" / "0" / "eval_bsc_marl_eval.json").read_text())
    seed_run = marl["marine_rl"]["navigation"]["maddpg"]["seed_0"]
    assert len(seed_run["absolute_metrics"]["success"]) == 100


def test_a_bad_job_of_a_sweep_reports_and_the_others_run(tmp_path):
    out = run(
        [
            *PID_SWEEP,
            "seed=0,-1",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
        ],
        tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "error: seed=-1 must be an integer >= 0" in out.stderr
    assert [p.parent.name for p in (tmp_path / "sweep").glob("*/eval.json")] == [
        "navigation_pid_seed0_0"
    ]
