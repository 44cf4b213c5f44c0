"""Training entry point: smoke runs, TensorBoard, checkpoints, resume, bad input."""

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

from marine_rl.experiment import train
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.resources import load_conf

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
        "scenario": {"name": scenario},
        "algo": {"name": algo},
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
        "train/group_return/ships",
        "final/success_rate",
        "final/collision_rate",
    }
    if any(e.value > 0 for e in acc.Scalars("eval/success_rate")):
        expected.add("eval/steps_to_goal_mean")  # defined once an episode has succeeded
    missing = expected - scalars
    assert not missing, f"missing {missing}; have {sorted(scalars)}"
    assert "messages/values" in acc.Tags()["histograms"]
    # per-encounter success of the evaluations, one rate per encounter type that occurred
    by_encounter = {t for t in scalars if t.startswith("eval/success_by_encounter/")}
    assert by_encounter, sorted(scalars)
    for tag in by_encounter:
        _, _, kind, stat = tag.split("/")
        assert kind in ("head_on", "crossing", "overtaking") and stat in ("rate", "n"), tag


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
    err = interrupted.stderr.read()
    assert interrupted.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "resume with: python -m marine_rl.train" in err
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
        (["+scenario=navigation"], "no algo: add +algo=<name> with one of"),
        (["+algo=maddpg"], "no scenario: add +scenario=<name>"),
        (
            ["+scenario=collision", "+algo=maddpg", "experiment.frames=-5"],
            "experiment.frames=-5 is out of range",
        ),
        (
            ["+scenario=collision", "+algo=maddpg", "experiment.output_dir=/proc/forbidden"],
            "experiment.output_dir='/proc/forbidden' cannot be created",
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
    assert "resume refused" in err and "scenario.name 'navigation' -> 'collision'" in err
    assert len(err.strip().splitlines()) == 1
    assert (tmp_path / "checkpoint.pt").read_bytes() == before


def test_evaluate_cli_prints_json_and_takes_a_channel_override(tmp_path):
    run_dir, out_dir = tmp_path / "run", tmp_path / "evaluation"
    train(raw_config("collision", "maddpg", channel="perfect"), run_dir)
    before = sorted(p.name for p in run_dir.iterdir())
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "marine_rl.evaluate",
            str(run_dir),
            "episodes=24",
            "+channel=awgn",
            "channel.snr_db=5",
            f"output_dir={out_dir}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    # the outputs go to output_dir, named by the channel; the run dir is left as it was
    assert sorted(p.name for p in run_dir.iterdir()) == before
    assert json.loads((out_dir / "eval_awgn.json").read_text()) == json.loads(
        out.stdout.strip().splitlines()[-1]
    )
    marl = json.loads((out_dir / "eval_awgn_marl_eval.json").read_text())
    absolute = marl["marine_rl"]["collision"]["maddpg"]["seed_0"]["absolute_metrics"]
    assert len(absolute["success"]) == 24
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
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1
    assert "nope" in bad.stderr and "Traceback" not in bad.stderr


def test_export_drops_the_buffer_and_evaluates_like_the_run(tmp_path, monkeypatch):
    from marine_rl.evaluate import main as evaluate_main
    from marine_rl.export import export_run

    monkeypatch.chdir(tmp_path)  # Hydra's own run dir (outputs/evaluate/…) lands here
    run, model = tmp_path / "run", tmp_path / "model"
    train(raw_config("navigation", "maddpg"), run)
    export_run(run, model)
    assert (model / "checkpoint.pt").stat().st_size < (run / "checkpoint.pt").stat().st_size
    assert load_checkpoint(model)["buffer"] is None
    assert (model / "config.yaml").is_file() and (model / "eval.json").is_file()
    for target in (run, model):
        out = tmp_path / f"eval_{target.name}"
        args = [str(target), "episodes=20", "seed=5", "tag=check", f"output_dir={out}"]
        assert evaluate_main(args) == 0
        assert not (target / "eval_check.json").exists()  # outputs stay out of the model dir
    same = [
        json.loads((tmp_path / f"eval_{d}" / "eval_check.json").read_text())
        for d in ("run", "model")
    ]
    assert same[0] == same[1]


def test_keep_best_saves_the_best_evaluated_policy_and_scores_it_on_the_final_episodes(
    tmp_path, monkeypatch
):
    from marine_rl.evaluate import main as evaluate_main
    from marine_rl.export import export_run

    monkeypatch.chdir(tmp_path)  # Hydra's own run dir (outputs/evaluate/…) lands here
    summary = train(raw_config("navigation", "maddpg", frames=1200, keep_best=True), tmp_path)
    curve = {}  # training-time evaluations, frames -> success
    for path in glob.glob(str(tmp_path / "tb" / "**" / "events.*"), recursive=True):
        acc = EventAccumulator(path)
        acc.Reload()
        if "eval/success_rate" in acc.Tags()["scalars"]:  # not the hparams table's file
            curve.update({e.step: e.value for e in acc.Scalars("eval/success_rate")})
    assert sorted(curve) == [400, 800, 1200]
    best = json.loads((tmp_path / "eval_best.json").read_text())
    first_best = min(f for f, v in curve.items() if v == max(curve.values()))
    assert best["frames"] == first_best and best["selection_success_rate"] == max(curve.values())
    assert best["episodes"] == summary["episodes"] == 32  # the final evaluation's episodes
    assert load_checkpoint(tmp_path / "best.pt")["frames"] == first_best
    out = tmp_path / "evaluation"
    assert (
        evaluate_main([str(tmp_path / "best.pt"), "episodes=8", "tag=check", f"output_dir={out}"])
        == 0
    )
    assert json.loads((out / "eval_check.json").read_text())["checkpoint_frames"] == first_best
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


# ---- the command line's validation: before torch, before Hydra's run dir ---------------------
def _timed_cli(args: list[str], cwd, *flags: str) -> tuple[subprocess.CompletedProcess, float]:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, *flags, "-m", "marine_rl.train", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    return out, time.perf_counter() - start


def _imported_modules(importtime_stderr: str) -> set[str]:
    """Top-level package names of ``python -X importtime`` lines ("import time: a | b | name")."""
    names = set()
    for line in importtime_stderr.splitlines():
        if line.startswith("import time:") and line.count("|") == 2:
            name = line.rsplit("|", 1)[1].strip()
            if name != "package":  # the header line
                names.add(name.split(".")[0])
    return names


@pytest.mark.parametrize(
    ("args", "field", "needle"),
    [
        # an unknown key, overridden or appended
        (["scenario.speed_of_light=1"], "scenario.speed_of_light", "not in 'NavigationConfig'"),
        (["+algo.learning_rate=0.1"], "algo.learning_rate", "is not a field of algo: allowed"),
        # wrong types
        (["algo.batch_size=big"], "algo.batch_size", "algo.batch_size='big' must be an integer"),
        (["scenario.goal_radius=far"], "scenario.goal_radius", "'far' must be a number"),
        (["experiment.progress=maybe"], "experiment.progress", "'maybe': allowed true or false"),
        # out of range, also as the second value of a sweep
        (
            ["scenario.n_landmarks=0"],
            "scenario.n_landmarks",
            "=0 is out of range: allowed [1, inf)",
        ),
        (
            ["-m", "seed=0,1", "scenario.goal_radius=-2,-3"],  # every job: refused
            "scenario.goal_radius",
            "scenario.goal_radius=-2.0 is out of range: allowed (0, inf)",
        ),
    ],
    ids=["unknown", "unknown_appended", "int", "float", "bool", "range", "range_in_sweep"],
)
def test_cli_bad_value_is_one_line_before_torch_and_creates_nothing(tmp_path, args, field, needle):
    args = ["+scenario=navigation", "+algo=maddpg", *args]
    out, wall = _timed_cli(args, tmp_path)
    _, interpreter = _timed_cli([], tmp_path, "-c", "pass")  # python -c pass (no -m)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("error: ") and field in lines[0] and needle in lines[0], lines[0]
    assert "Traceback" not in out.stderr and out.stdout == ""
    assert list(tmp_path.iterdir()) == []  # no Hydra run dir, no outputs/, no multirun/
    assert wall < 3.0, f"{wall:.2f} s"
    # the better of two runs (a busy CI stalls); importing torch alone takes 2-3 s on 2 cores
    wall = min(wall, _timed_cli(args, tmp_path)[1])
    assert wall - interpreter < 1.5, f"validation took {wall - interpreter:.2f} s"
    # the validation path does not import torch (nor torchrl / tensordict)
    traced, _ = _timed_cli(args, tmp_path, "-X", "importtime")
    assert traced.returncode == 2
    modules = _imported_modules(traced.stderr)
    assert {"hydra", "omegaconf", "marine_rl"} <= modules  # the trace is read right
    assert not modules & {"torch", "torchrl", "tensordict"}
    errors = [ln for ln in traced.stderr.splitlines() if not ln.startswith("import time:")]
    assert errors == lines
    assert list(tmp_path.iterdir()) == []


def test_cfg_job_prints_the_resolved_config_without_training(tmp_path):
    out, _ = _timed_cli(
        ["+scenario=collision", "+algo=maddpg", "seed=3", "algo.batch_size=64", "--cfg", "job"],
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    import yaml

    cfg = yaml.safe_load(out.stdout)
    assert cfg["seed"] == 3 and cfg["scenario"]["name"] == "collision"
    # the scenario's choices are filled in: its default channel, budget and MADDPG defaults
    assert cfg["channel"] == {"name": "awgn", "p_e": None, "snr_db": 10.0, "sigma2": None}
    assert cfg["experiment"]["frames"] == 600_000 and cfg["experiment"]["num_envs"] == 64
    assert cfg["algo"]["batch_size"] == 64 and cfg["algo"]["actor_hidden"] == [256, 256]
    assert cfg["algo"]["lr_actor"] == 5e-4 and cfg["algo"]["ou_sigma"] == 0.3
    assert list(tmp_path.iterdir()) == []


def test_default_run_dir_names_scenario_algo_and_seed(tmp_path):
    proc = _cli("+scenario=navigation", "+algo=pid", "+experiment=smoke", "seed=2", cwd=tmp_path)
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err[-2000:]
    (run_dir,) = (tmp_path / "outputs").glob("navigation_pid_seed2/*")
    assert (run_dir / "eval.json").is_file() and (run_dir / "config.yaml").is_file()
    assert json.loads(out.strip().splitlines()[-1]) == json.loads(
        (run_dir / "eval.json").read_text()
    )
