"""Hydra multirun with the joblib launcher: two tiny trainings in parallel."""

import json
import os
import subprocess
import sys


def test_joblib_multirun_trains_two_seeds_in_parallel(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [
        sys.executable,
        "-m",
        "marine_rl.train",
        "-m",
        "seed=0,1",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={sweep}",
        "+scenario=navigation",
        "+algo=maddpg",
        "+experiment=smoke",
        "experiment.frames=400",
    ]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    out = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    # one subdir per job: <scenario>_<algo>_seed<seed>_<job number>
    jobs = [sweep / f"navigation_maddpg_seed{i}_{i}" for i in (0, 1)]
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == [p.name for p in jobs]
    results = [json.loads((job / "eval.json").read_text()) for job in jobs]
    configs = [(job / "config.yaml").read_text() for job in jobs]
    assert "seed: 0" in configs[0] and "seed: 1" in configs[1]
    assert all(r["frames"] >= 400 for r in results)
    assert "Joblib.Parallel" in out.stdout + out.stderr  # Hydra's launcher announced itself
