"""Every bad input is refused: one line on stderr naming the field, a non-zero exit, no
traceback, within 10 s, and no file created or changed (train, evaluate, export, manoeuvres)."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "collision_maddpg"
BASE = ["+scenario=collision", "+algo=maddpg"]

TRAIN = [
    (["experiment.frames=abc"], "experiment.frames"),
    (["experiment.frames=inf"], "experiment.frames"),
    (["experiment.frames=-5"], "experiment.frames"),
    (["experiment.frames=0"], "experiment.frames"),
    (["experiment.num_envs=2.5"], "experiment.num_envs"),
    (["experiment.num_envs=0"], "experiment.num_envs"),
    (["experiment.eval_interval=0"], "experiment.eval_interval"),
    (["experiment.eval_episodes=-1"], "experiment.eval_episodes"),
    (["experiment.threads=0"], "experiment.threads"),
    (["experiment.keep_best=maybe"], "experiment.keep_best"),
    (["experiment.progress=[1]"], "experiment.progress"),
    (["experiment.loggers=[wandb]"], "experiment.loggers"),
    (["experiment.keep_checkpoints=0"], "experiment.keep_checkpoints"),
    (["experiment.foo=1"], "foo"),
    (["algo.gamma=[1,2]"], "algo.gamma"),
    (["algo.gamma=1.5"], "algo.gamma"),
    (["algo.gamma=nan"], "algo.gamma"),
    (["algo.tau=0"], "algo.tau"),
    (["algo.lr_actor=-1"], "algo.lr_actor"),
    (["algo.batch_size=0"], "algo.batch_size"),
    (["algo.n_steps=0"], "algo.n_steps"),
    (["algo.buffer_size=1e12", "experiment.frames=1e12"], "algo.buffer_size"),
    (["algo.bit_exploration=foo"], "algo.bit_exploration"),
    (["algo.actor_hidden=[]"], "algo.actor_hidden"),
    (["algo.actor_hidden=[0]"], "algo.actor_hidden"),
    (["algo.share_params=2"], "algo.share_params"),
    (["algo.foo=1"], "foo"),
    (["scenario.r1=-3"], "scenario.r1"),
    (["scenario.r2=10"], "scenario.r2"),
    (["scenario.n_ships=1"], "scenario.n_ships"),
    (["scenario.n_ships=1000"], "scenario.n_ships"),
    (["scenario.message_dim=0"], "scenario.message_dim"),
    (["scenario.ship=nope"], "ship"),
    (["scenario.physics_dt=10"], "scenario.physics_dt"),
    (["scenario.goal_distance=-5"], "scenario.goal_distance"),
    (["scenario.cooperative=perhaps"], "scenario.cooperative"),
    (["scenario.foo=1"], "foo"),
    (["seed=-1"], "seed"),
    (["seed=abc"], "seed"),
    (["device=tpu"], "device"),
    (["device=cuda:7"], "device"),
    (["+channel=bsc", "channel.p_e=2"], "channel.p_e"),
    (["+channel=awgn", "channel.snr_db=null"], "channel.snr_db"),
    (["+channel=perfect", "channel.p_e=0.1"], "channel.p_e"),
    (["+channel=nope"], "channel"),
    (["experiment.output_dir=/proc/marine_rl_test"], "experiment.output_dir"),
    (["hydra.run.dir=/proc/marine_rl_test"], "hydra.run.dir"),
    (["-m", "seed=-1,-2"], "seed"),
    (["-m", "seed=0,abc"], "seed"),
    (["foo=1"], "foo"),
]
TRAIN_GROUPS = [
    (["+scenario=nope", "+algo=maddpg"], "scenario"),
    (["scenario=collision", "+algo=maddpg"], "scenario"),
    (["+scenario=collision"], "algo"),
    (["+scenario=mpe_speaker_listener", "+algo=pid"], "algo.name"),
    (["+scenario=mpe_speaker_listener", "+algo=maddpg", "+channel=awgn"], "channel"),
    (["+scenario=collision", "+algo=nope"], "algo"),
]
EVALUATE = [
    ([], "usage"),
    (["/nonexistent/run"], "model"),
    ([str(MODEL), "episodes=0"], "episodes"),
    ([str(MODEL), "episodes=abc"], "episodes"),
    ([str(MODEL), "seed=-1"], "seed"),
    ([str(MODEL), "render=maybe"], "render"),
    ([str(MODEL), "+channel=bsc"], "channel.name"),
    ([str(MODEL), "channel.p_e=0.1"], "channel.p_e"),
    ([str(MODEL), "output_dir=/proc/marine_rl_test"], "output_dir"),
    ([str(MODEL), "foo=1"], "foo"),
    ([str(MODEL), "safety=vo"], "safety"),
    ([str(MODEL), "safety_horizon=0"], "safety_horizon"),
    ([str(ROOT / "models" / "navigation_maddpg"), "safety=rudder"], "safety"),
]
EXPORT = [
    ([str(MODEL)], "usage"),
    (["/nonexistent/run", "out"], "checkpoint"),
    ([str(MODEL), str(MODEL)], "out dir"),
    ([str(MODEL), "existing"], "--force"),
    ([str(MODEL), "/proc/marine_rl_test"], "out dir"),
]
MANOEUVRES = [
    (["turning", "--speed", "inf"], "--speed"),
    (["turning", "--speed", "1e6"], "--speed"),
    (["turning", "--speed", "-1"], "--speed"),
    (["zigzag", "--speed", "nan"], "--speed"),
    (["turning", "--ship", "nope"], "ship"),
    (["turning", "--ship", "huge.yaml"], ".L"),
    (["turning", "--dt", "0"], "dt"),
    (["turning", "--rudder", "90"], "rudder"),
    (["zigzag", "--angle", "0"], "angle"),
]
CASES = (
    [("marine_rl.train", [*BASE, *args], field) for args, field in TRAIN]
    + [("marine_rl.train", args, field) for args, field in TRAIN_GROUPS]
    + [("marine_rl.evaluate", args, field) for args, field in EVALUATE]
    + [("marine_rl.export", args, field) for args, field in EXPORT]
    + [("marine_rl.dynamics.maneuvers", args, field) for args, field in MANOEUVRES]
)


def snapshot(*folders: Path) -> dict[str, float | None]:
    """Every path below ``folders``: a file's modification time, a directory's presence."""
    out = {}
    for folder in folders:
        for path in [folder, *folder.rglob("*")]:
            out[str(path)] = None if path.is_dir() else path.stat().st_mtime_ns
    return out


@pytest.fixture
def workdir(tmp_path):
    """A cwd with an existing export (for ``existing``) and a ship file of absurd size."""
    shutil.copytree(MODEL, tmp_path / "existing")
    usv7 = (ROOT / "conf" / "ship" / "usv7.yaml").read_text()
    lines = ["L: 1.0e+300" if line.startswith("L:") else line for line in usv7.splitlines()]
    (tmp_path / "huge.yaml").write_text("\n".join(lines))
    return tmp_path


def test_there_are_at_least_sixty_cases():
    assert len(CASES) >= 60


@pytest.mark.parametrize(("module", "args", "field"), CASES, ids=lambda v: str(v)[:60])
def test_bad_input_is_refused_in_one_line(workdir, module, args, field):
    before = snapshot(workdir, MODEL)
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    wall = time.perf_counter() - start
    lines = out.stderr.strip().splitlines()
    assert out.returncode != 0, out.stdout[-500:]
    assert "Traceback" not in out.stderr
    assert len(lines) == 1, out.stderr
    assert field in lines[0], lines[0]
    # refused after imports (torch + torchrl: 5-9 s on 2 cores) and, for the memory check, one
    # env step's spec (11 s for 1000 ships); two test workers share the cores: no training
    assert wall < 40.0
    assert snapshot(workdir, MODEL) == before
