"""Training entry point: smoke runs, TensorBoard, checkpoints, resume, bad input (SPEC L5–L8, Q)."""

import glob
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import load_conf
from marine_rl.experiment import train

SMOKE = {
    "frames": 800,
    "num_envs": 8,
    "eval_interval": 400,
    "eval_episodes": 16,
    "final_eval_episodes": 32,
    "checkpoint_interval": 400,
    "progress": False,
    "threads": 1,
}


def raw_config(scenario: str, algo: str, channel: str | None = None, **experiment) -> dict:
    return {
        "seed": 0,
        "device": "cpu",
        "scenario": load_conf("scenario", scenario),
        "algo": load_conf("algo", algo),
        "channel": load_conf("channel", channel) if channel else None,
        "experiment": {**SMOKE, **experiment},
    }


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
@pytest.mark.parametrize("algo", ["maddpg", "iddpg", "mappo", "ippo", "pid"])
def test_smoke_training_writes_eval_json(tmp_path, scenario, algo):
    summary = train(raw_config(scenario, algo), tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == summary
    assert saved["episodes"] == 32
    assert 0.0 <= saved["success_rate"] <= 1.0
    low, high = saved["success_ci95"]
    assert low <= saved["success_rate"] <= high
    if scenario == "collision":
        assert {"collision_rate", "colregs_compliance_rate", "success_by_encounter"} <= set(saved)
    if algo != "pid":
        ckpt = load_checkpoint(tmp_path)
        assert ckpt["counters"]["frames"] == ckpt["frames"] >= SMOKE["frames"]


def test_tensorboard_has_the_spec_scalars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    train(raw_config("collision", "maddpg"), tmp_path)
    acc = EventAccumulator(glob.glob(str(tmp_path / "tb"))[0])
    acc.Reload()
    scalars = set(acc.Tags()["scalars"])
    expected = {
        "train/episode_return",
        "train/success_rate",
        "train/collision_rate",
        "eval/success_rate",
        "eval/return_mean",
        "eval/collision_rate",
        "eval/colregs_compliance_rate",
        "loss/loss_value_ships",
        "loss/loss_actor_ships",
        "messages/norm_mean",
        "perf/frames_per_s",
    }
    if any(e.value > 0 for e in acc.Scalars("eval/success_rate")):
        expected.add("eval/steps_to_goal_mean")  # defined once an episode has succeeded
    missing = expected - scalars
    assert not missing, f"missing {missing}; have {sorted(scalars)}"
    assert "messages/values" in acc.Tags()["histograms"]


def _cli(*args: str, cwd) -> subprocess.Popen:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen(
        [sys.executable, "-m", "marine_rl.train", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_sigterm_leaves_a_checkpoint_and_resume_matches_an_uninterrupted_run(tmp_path):
    common = [
        "+scenario=navigation",
        "+algo=maddpg",
        "experiment.frames=2400",
        "experiment.num_envs=8",
        "experiment.eval_interval=800",
        "experiment.eval_episodes=16",
        "experiment.final_eval_episodes=32",
        "experiment.checkpoint_interval=200",
        "experiment.progress=false",
        "experiment.threads=1",
        "algo.batch_size=64",
        "algo.updates_per_batch=4",
    ]
    full, part = tmp_path / "full", tmp_path / "part"
    reference = _cli(*common, f"experiment.output_dir={full}", cwd=tmp_path)
    interrupted = _cli(*common, f"experiment.output_dir={part}", cwd=tmp_path)
    deadline = time.time() + 240
    while not (part / "checkpoint.pt").exists() and time.time() < deadline:
        time.sleep(0.2)
    interrupted.send_signal(signal.SIGTERM)
    interrupted.wait(timeout=240)
    assert interrupted.returncode == 0, interrupted.stderr.read()
    stopped = load_checkpoint(part)
    assert 0 < stopped["frames"] < 2400, "the run must stop part-way for this test to mean anything"
    assert not (part / "eval.json").exists()
    resumed = _cli(*common, f"experiment.output_dir={part}", cwd=tmp_path)
    for proc in (reference, resumed):
        proc.wait(timeout=300)
        assert proc.returncode == 0, proc.stderr.read()
    a, b = load_checkpoint(full), load_checkpoint(part)
    assert a["counters"] == b["counters"]
    eval_a = json.loads((full / "eval.json").read_text())
    eval_b = json.loads((part / "eval.json").read_text())
    assert eval_a == eval_b
    for key, value in a["algo"]["loss"].items():
        torch.testing.assert_close(value, b["algo"]["loss"][key], rtol=0, atol=0)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["scenario=collision", "+algo=maddpg"], "write +scenario=collision"),
        (["+scenario=collision", "+algo=madpg"], "algo='madpg' is unknown: choose one of"),
        (["+scenario=collision", "+algo=maddpg", "+channel=bsc", "channel.p_e=2"], "channel.p_e=2"),
        (["+scenario=navigation"], "no algorithm: add +algo=<name>"),
        (["+algo=maddpg"], "no scenario: add +scenario=<name>"),
        (
            ["+scenario=collision", "+algo=maddpg", "experiment.frames=-5"],
            "experiment.frames=-5 is out of range",
        ),
        (
            ["+scenario=collision", "+algo=maddpg", "experiment.output_dir=/proc/forbidden"],
            "is not writable",
        ),
        (
            ["+scenario=navigation", "+algo=maddpg", "experiment.keep_best=maybe"],
            "experiment.keep_best='maybe': allowed true or false",
        ),
        (
            ["+scenario=collision", "+algo=mappo", "scenario.cooperative=sometimes"],
            "cooperative='sometimes': allowed true or false",
        ),
    ],
)
def test_bad_input_is_one_line_and_trains_nothing(tmp_path, args, needle):
    proc = _cli(*args, "experiment.progress=false", cwd=tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    assert not list(tmp_path.rglob("checkpoint.pt"))


def test_a_checkpoint_from_another_scenario_is_refused(tmp_path):
    train(raw_config("navigation", "maddpg"), tmp_path)
    before = (tmp_path / "checkpoint.pt").read_bytes()
    proc = _cli(
        "+scenario=collision",
        "+algo=maddpg",
        f"experiment.output_dir={tmp_path}",
        "experiment.progress=false",
        cwd=tmp_path,
    )
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0
    assert "is from scenario 'navigation', this run is 'collision'" in err
    assert len(err.strip().splitlines()) == 1
    assert (tmp_path / "checkpoint.pt").read_bytes() == before


def test_evaluate_cli_prints_json_and_takes_a_channel_override(tmp_path):
    train(raw_config("collision", "maddpg", channel="perfect"), tmp_path)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "marine_rl.evaluate",
            str(tmp_path),
            "episodes=24",
            "+channel=awgn",
            "channel.snr_db=5",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    for key in (
        "success_rate",
        "success_ci95",
        "steps_to_goal_mean",
        "episodes",
        "collision_rate",
        "colregs_compliance_rate",
        "success_by_encounter",
    ):
        assert key in result
    assert result["episodes"] == 24 and result["channel"] == "awgn"
    bad = subprocess.run(
        [sys.executable, "-m", "marine_rl.evaluate", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1


def test_export_drops_the_buffer_and_evaluates_like_the_run(tmp_path):
    from marine_rl.evaluate import main as evaluate_main
    from marine_rl.export import export_run

    run, model = tmp_path / "run", tmp_path / "model"
    train(raw_config("navigation", "maddpg"), run)
    export_run(run, model)
    assert (model / "checkpoint.pt").stat().st_size < (run / "checkpoint.pt").stat().st_size
    assert load_checkpoint(model)["buffer"] is None
    assert (model / "config.yaml").is_file() and (model / "eval.json").is_file()
    for target in (run, model):
        assert evaluate_main([str(target), "episodes=20", "seed=5", "tag=check"]) == 0
    same = [json.loads((d / "eval_check.json").read_text()) for d in (run, model)]
    assert same[0] == same[1]


def test_keep_best_saves_the_best_evaluated_policy_and_scores_it_on_the_final_episodes(tmp_path):
    from marine_rl.evaluate import main as evaluate_main
    from marine_rl.export import export_run

    summary = train(raw_config("navigation", "maddpg", frames=1200, keep_best=True), tmp_path)
    curve = {}  # training-time evaluations, frames -> success
    for path in glob.glob(str(tmp_path / "tb" / "**" / "events.*"), recursive=True):
        acc = EventAccumulator(path)
        acc.Reload()
        curve.update({e.step: e.value for e in acc.Scalars("eval/success_rate")})
    best = json.loads((tmp_path / "eval_best.json").read_text())
    first_best = min(f for f, v in curve.items() if v == max(curve.values()))
    assert best["frames"] == first_best and best["selection_success_rate"] == max(curve.values())
    assert best["episodes"] == summary["episodes"] == 32  # the final evaluation's episodes
    assert load_checkpoint(tmp_path / "best.pt")["frames"] == first_best
    assert evaluate_main([str(tmp_path / "best.pt"), "episodes=8", "tag=check"]) == 0
    export_run(tmp_path / "best.pt", tmp_path / "model")  # the best policy with its own score
    assert json.loads((tmp_path / "model" / "eval.json").read_text()) == best
    assert load_checkpoint(tmp_path / "model")["frames"] == first_best


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no GPU")
@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_smoke_training_on_cuda(tmp_path, scenario):
    raw = raw_config(scenario, "maddpg")
    raw["device"] = "cuda"
    summary = train(raw, tmp_path)
    assert summary["episodes"] == 32
