"""Nothing lost: SIGTERM, kill -9 and a second process on the same run directory.

A small collision run whose replay buffer (1000 transitions) wraps three times: resumed after a
SIGTERM it ends bit for bit where the uninterrupted run ends; killed with SIGKILL at random
moments (during checkpoint writes included) it always leaves a loadable checkpoint.
"""

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from marine_rl.experiment import Experiment
from marine_rl.experiment.checkpoint import load_checkpoint

ARGS = [
    "+scenario=collision",
    "+algo=maddpg",
    "algo.buffer_size=1000",
    "algo.batch_size=64",
    "algo.updates_per_batch=4",
    "experiment.frames=3200",
    "experiment.num_envs=8",
    "experiment.eval_interval=1600",
    "experiment.eval_episodes=16",
    "experiment.final_eval_episodes=32",
    "experiment.checkpoint_interval=320",
    "experiment.progress=false",
]


def train(run_dir: Path, *extra: str, wait: bool = True):
    """The training process; waited for (a ``CompletedProcess``) unless ``wait=False``."""
    cmd = [sys.executable, "-m", "marine_rl.train", *ARGS, *extra]
    cmd.append(f"experiment.output_dir={run_dir}")
    if wait:
        return subprocess.run(cmd, cwd=run_dir.parent, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(
        cmd, cwd=run_dir.parent, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def wait_for(predicate, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


def load_frames(run_dir: Path) -> int:
    """Frames of the run's last checkpoint (0 before the first)."""
    try:
        return load_checkpoint(run_dir)["frames"]
    except Exception:  # not written yet, or being replaced
        return 0


def leaves(tree, prefix=""):
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from leaves(value, f"{prefix}/{key}")
    elif isinstance(tree, list | tuple):
        for i, value in enumerate(tree):
            yield from leaves(value, f"{prefix}/{i}")
    else:
        yield prefix, tree


def same(a, b) -> bool:
    if torch.is_tensor(a):
        return torch.is_tensor(b) and a.dtype == b.dtype and torch.equal(a, b)
    return a == b


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("whole") / "run"
    assert train(run_dir).returncode == 0
    return run_dir


def test_sigterm_then_resume_equals_the_uninterrupted_run_after_the_buffer_wrapped(
    tmp_path, uninterrupted
):
    run_dir = tmp_path / "run"
    proc = train(run_dir, wait=False)
    wait_for(lambda: load_frames(run_dir) >= 1280 or proc.poll() is not None)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM
    line = err.strip().splitlines()[-1]
    assert (
        "stopped by SIGTERM at frame" in line and "resume with: python -m marine_rl.train" in line
    )
    stopped = load_checkpoint(run_dir)
    assert 1280 <= stopped["frames"] < 3200 and not (run_dir / "eval.json").exists()
    assert stopped["buffer"]["writer"]["_write_count"] > 1000  # the buffer has wrapped
    assert train(run_dir).returncode == 0

    a, b = load_checkpoint(uninterrupted), load_checkpoint(run_dir)
    assert json.loads((uninterrupted / "eval.json").read_text()) == json.loads(
        (run_dir / "eval.json").read_text()
    )
    left, right = dict(leaves(a["algo"])), dict(leaves(b["algo"]))
    assert left.keys() == right.keys() and all(same(left[k], right[k]) for k in left)
    assert a["buffer"]["writer"] == b["buffer"]["writer"]
    first, second = (Experiment(c["config"], d) for d, c in ((uninterrupted, a), (run_dir, b)))
    first.load_state_dict(a)
    second.load_state_dict(b)
    size = len(first.algo.buffer)
    assert size == len(second.algo.buffer) == 1000
    assert (first.algo.buffer.storage[:size] == second.algo.buffer.storage[:size]).all()


def test_kill_9_at_random_moments_leaves_a_loadable_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    rng = random.Random(0)
    for _ in range(3):
        proc = train(run_dir, "experiment.frames=100000", wait=False)
        wait_for(lambda: (run_dir / "checkpoint.pt").exists())
        time.sleep(rng.uniform(0.0, 2.0))  # often inside a checkpoint write: one every batch
        proc.kill()
        proc.wait()
        ckpt = load_checkpoint(run_dir)
        experiment = Experiment(ckpt["config"], run_dir)
        experiment.load_state_dict(ckpt)  # the replay buffer it names is complete
        assert len(experiment.algo.buffer) == ckpt["buffer"]["size"]
    leftovers = [p.name for p in run_dir.iterdir() if ".tmp-" in p.name]
    assert all(name.startswith(".") for name in leftovers)  # temporaries only, never live names


def test_a_second_process_is_refused_and_a_killed_one_leaves_no_stale_lock(tmp_path):
    run_dir = tmp_path / "run"
    first = train(run_dir, "experiment.frames=100000", wait=False)
    wait_for(lambda: (run_dir / "checkpoint.pt").exists())
    second = train(run_dir, "experiment.frames=100000")
    assert second.returncode == 2
    message = second.stderr.strip().splitlines()[-1]
    assert f"is in use by pid {first.pid}" in message
    first.kill()
    first.wait()
    third = train(run_dir, "experiment.frames=100000", wait=False)
    wait_for(lambda: f"pid {third.pid}" in (run_dir / ".lock").read_text())
    third.kill()
    third.wait()


@pytest.mark.parametrize("change", ["seed=7", "scenario.n_ships=4"])
def test_a_resume_with_another_config_is_refused_and_touches_nothing(tmp_path, change):
    run_dir = tmp_path / "run"
    assert train(run_dir, "experiment.frames=640").returncode == 0
    before = {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in run_dir.rglob("*")}
    config = (run_dir / "config.yaml").read_text()
    out = train(run_dir, "experiment.frames=640", change)
    assert out.returncode == 2
    line = out.stderr.strip().splitlines()
    assert len(line) == 1 and "resume refused" in line[0] and change.split("=")[0] in line[0]
    assert {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in run_dir.rglob("*")} == before
    assert (run_dir / "config.yaml").read_text() == config
    assert yaml.safe_load(config)["seed"] == 0


def test_a_resume_may_extend_the_budget(tmp_path):
    run_dir = tmp_path / "run"
    assert train(run_dir, "experiment.frames=640").returncode == 0
    assert train(run_dir, "experiment.frames=960").returncode == 0
    assert load_checkpoint(run_dir)["frames"] == 960
    assert os.path.exists(run_dir / "eval.json")


def test_retention_keeps_the_last_checkpoints_and_one_buffer(tmp_path):
    run_dir = tmp_path / "run"
    assert train(run_dir, "experiment.frames=1600", "experiment.keep_checkpoints=3").returncode == 0
    kept = sorted(p.name for p in run_dir.glob("checkpoint-*.pt"))
    assert kept == ["checkpoint-1280.pt", "checkpoint-1600.pt"]  # with checkpoint.pt: three
    named = set(load_checkpoint(run_dir)["buffer"]["chunks"].values())
    assert {p.name for p in (run_dir / "buffer").iterdir()} == named  # nothing stale


def test_without_the_buffer_a_resume_says_so(tmp_path):
    run_dir = tmp_path / "run"
    assert train(run_dir, "experiment.frames=640", "experiment.save_buffer=false").returncode == 0
    assert load_checkpoint(run_dir)["buffer"] is None and not (run_dir / "buffer").exists()
    out = train(run_dir, "experiment.frames=960", "experiment.save_buffer=false")
    assert out.returncode == 0
    assert "no replay buffer" in out.stderr and "not an exact resume" in out.stderr
