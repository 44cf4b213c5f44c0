"""X12 transfer: speaker–listener policies scored on every simulator of the task.

    python experiments/x12_transfer.py runs/X12_vmas/mappo_s1 runs/X12/mappo_s1 [--episodes 1000]

Each policy (a run or model directory of ``mpe_speaker_listener`` or ``vmas_speaker_listener``)
plays the same number of held-out episodes, deterministically, on the VMAS twin, on mpe2 with
openai's integration order (``scenario.integrator=openai``: the new velocity moves the listener
in the same step, as in the MADDPG paper's MPE and in VMAS) and on mpe2 as it is (the position
moves with the previous step's velocity). A policy that scores alike on all three shows that the
simulators pose the same task; a policy trained on one that fails on all three failed to learn.

Writes ``experiments/results/X12_transfer.json``: the policies scored now replace their earlier
entries, the others are kept.
"""

from __future__ import annotations

from pathlib import Path

import torch
from results_data import parse_policy_args, write_policy_rows

from marine_rl.envs import make_env
from marine_rl.experiment.checkpoint import load_checkpoint
from marine_rl.experiment.evaluation import evaluate_policy
from marine_rl.experiment.policy import policy_from_checkpoint
from marine_rl.resources import find_model

#: (label, scenario fields) of each simulator
SIMULATORS = (
    ("vmas", {"name": "vmas_speaker_listener"}),
    ("mpe2_openai", {"name": "mpe_speaker_listener", "integrator": "openai"}),
    ("mpe2", {"name": "mpe_speaker_listener", "integrator": "mpe2"}),
)


def score(policy_dir: Path, episodes: int, seed: int) -> dict:
    """The policy's target reach and mean final distance on each simulator."""
    ckpt = load_checkpoint(find_model(policy_dir))
    policy, _, _ = policy_from_checkpoint(ckpt)
    trained = ckpt["config"]["scenario"]
    action = {"listener_action": trained.get("listener_action", "xy")}
    row = {"policy": str(policy_dir), "trained_on": trained["name"], "episodes": episodes}
    if trained["name"] == "mpe_speaker_listener":
        row["trained_integrator"] = trained.get("integrator", "mpe2")
    for label, fields in SIMULATORS:
        env = make_env({**fields, **action}, num_envs=episodes, seed=seed, compile_kernels=False)
        summary, _, _ = evaluate_policy(env, policy, seed)
        row[label] = {k: summary[k] for k in ("success_rate", "final_distance_mean")}
    return row


def main(argv: list[str] | None = None) -> int:
    args = parse_policy_args(__doc__.splitlines()[0], argv)
    torch.set_num_threads(1)
    fresh = [score(p, args.episodes, args.seed) for p in args.policies]
    write_policy_rows("X12_transfer", fresh)
    for r in fresh:
        cells = ", ".join(
            f"{label} {r[label]['success_rate']:.1%} / {r[label]['final_distance_mean']:.3f}"
            for label, _ in SIMULATORS
        )
        print(f"{r['policy']} (trained on {r['trained_on']}): {cells}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
