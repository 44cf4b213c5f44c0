"""Episode metrics from rollouts, shared by training-time evaluation and ``evaluate.py``.

A rollout here is ``env.rollout(...)`` over ``E`` envs with ``break_when_any_done=False``: a
TensorDict ``[E, T]``. Each env contributes its **first** episode (up to its first ``done``), so
``E`` envs give ``E`` independent episodes (SPEC N6, A6, L8).

``mpe_speaker_listener`` (SPEC E4) has no ship info: its final distance is sqrt(−reward) at the
episode's last step (mpe2's team reward is −‖p_listener − p_goal‖²) and success ("target reach")
is a final distance below the scenario's ``reach_distance``.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from marine_rl.analysis.stats import wilson_interval
from marine_rl.envs.colregs import Encounter, colregs_compliance

ENCOUNTER_NAMES = {
    int(Encounter.HEAD_ON): "head_on",
    int(Encounter.CROSSING): "crossing",
    int(Encounter.OVERTAKING): "overtaking",
}


MPE_SCENARIO = "mpe_speaker_listener"


def team_reward_group(td: TensorDictBase) -> str:
    """The group whose reward is the team's: ``ships`` where it exists, else the first group."""
    groups = [
        k[0]
        for k in td.get("next").keys(True, True)
        if isinstance(k, tuple) and k[1:] == ("reward",)
    ]
    if not groups:
        raise KeyError("no (group, 'reward') entry under 'next'")
    return "ships" if "ships" in groups else groups[0]


def episode_reward_key(td: TensorDictBase) -> tuple[str, str, str]:
    """``("next", group, "episode_reward")`` of :func:`team_reward_group` (``RewardSum``'s sum)."""
    return ("next", team_reward_group(td), "episode_reward")


def mpe_distance(td: TensorDictBase) -> torch.Tensor:
    """Listener–goal distance after each step of an MPE speaker–listener rollout: sqrt(−r) [...]."""
    reward = td.get(("next", team_reward_group(td), "reward"))[..., 0, 0]
    return reward.neg().clamp_min(0.0).sqrt()


def first_episode_end(rollout: TensorDictBase) -> torch.Tensor:
    """Index [E] of each env's first ``done`` step (the last step if it never ended)."""
    done = rollout.get(("next", "done"))[..., 0]
    T = done.shape[-1]
    return torch.where(done.any(-1), done.float().argmax(-1), T - 1)


def _at(x: torch.Tensor, end: torch.Tensor) -> torch.Tensor:
    return x[torch.arange(x.shape[0], device=x.device), end]


def _path_length(rollout: TensorDictBase, end: torch.Tensor) -> torch.Tensor:
    """Distance sailed [m] per env and ship up to the end of the first episode: [E, n]."""
    start = rollout.get(("ships", "info", "position"))[:, :1]
    pos = torch.cat((start, rollout.get(("next", "ships", "info", "position"))), dim=1)
    seg = torch.linalg.vector_norm(pos[:, 1:] - pos[:, :-1], dim=-1)  # [E, T, n]
    valid = torch.arange(seg.shape[1], device=seg.device) <= end.unsqueeze(-1)
    return (seg * valid.unsqueeze(-1)).sum(1)


def _rate(flags: torch.Tensor) -> dict[str, float | list[float]]:
    k, n = int(flags.sum()), int(flags.numel())
    low, high = wilson_interval(k, n)
    return {"rate": k / n if n else float("nan"), "ci95": [low, high], "n": n}


def episode_metrics(
    rollout: TensorDictBase, scenario: str, reach_distance: float | None = None
) -> dict:
    """Per-episode tensors (``[E]`` or ``[E, n]``) of the scenario's metrics.

    ``reach_distance``: the success radius of ``mpe_speaker_listener`` (None: its default).
    """
    end = first_episode_end(rollout)
    if scenario == MPE_SCENARIO:
        from marine_rl.envs.mpe import DEFAULT_REACH_DISTANCE

        radius = DEFAULT_REACH_DISTANCE if reach_distance is None else reach_distance
        final = _at(mpe_distance(rollout), end)
        return {
            "steps": (end + 1).to(torch.float32),
            "final_distance": final,
            "success": final < radius,
        }
    info = rollout.get(("next", "ships", "info"))
    reached = _at(info.get("reached"), end)  # [E, n]
    steps = (end + 1).to(torch.float32)
    out = {
        "steps": steps,
        "final_distance": _at(info.get("distance"), end),
        "path_length": _path_length(rollout, end),
    }
    if scenario == "navigation":
        out["success"] = reached.all(-1)
        out["wrong_landmark_first"] = _at(info.get("wrong_landmark_first"), end).any(-1)
        return out
    collided = _at(info.get("collided"), end)[:, 0]
    out["success"] = reached.all(-1) & ~collided
    out["collision"] = collided
    out["min_separation"] = _at(info.get("min_separation"), end)[:, 0]
    first_info = rollout.get(("ships", "info"))
    encounter = first_info.get("encounter")[:, 0]  # labels at the start, [E, n, n]
    role = first_info.get("role")[:, 0]
    T = rollout.shape[1]
    valid = torch.arange(T, device=end.device) <= end.unsqueeze(-1)
    comp = colregs_compliance(
        info.get("position"), info.get("heading"), encounter, role, valid=valid
    )
    out["give_way_obligated"] = comp.ship_obligated  # [E, n]
    out["give_way_compliant"] = comp.ship_compliant & comp.ship_obligated
    out["encounter"] = encounter[:, 0, 1] if encounter.shape[-1] == 2 else torch.zeros_like(end)
    return out


def summarize(per_episode: dict, scenario: str) -> dict:
    """Aggregate per-episode metrics into the JSON of SPEC L8."""
    success = per_episode["success"]
    rate = _rate(success)
    if scenario == MPE_SCENARIO:
        return {
            "episodes": int(success.numel()),
            "success_rate": rate["rate"],
            "success_ci95": rate["ci95"],
            "final_distance_mean": float(per_episode["final_distance"].mean()),
            "final_distance_median": float(per_episode["final_distance"].median()),
        }
    ok_steps = per_episode["steps"][success]
    summary = {
        "episodes": int(success.numel()),
        "success_rate": rate["rate"],
        "success_ci95": rate["ci95"],
        "steps_to_goal_mean": float(ok_steps.mean()) if ok_steps.numel() else None,
        "final_distance_mean": float(per_episode["final_distance"].mean()),
        "path_length_mean": float(per_episode["path_length"].mean()),
    }
    if scenario == "navigation":
        summary["wrong_landmark_first_rate"] = float(
            per_episode["wrong_landmark_first"].float().mean()
        )
        return summary
    obligated = per_episode["give_way_obligated"]
    compliant = per_episode["give_way_compliant"]
    n_ob = int(obligated.sum())
    summary["collision_rate"] = float(per_episode["collision"].float().mean())
    summary["collision_ci95"] = _rate(per_episode["collision"])["ci95"]
    summary["colregs_compliance_rate"] = int(compliant.sum()) / n_ob if n_ob else None
    summary["min_separation_mean"] = float(per_episode["min_separation"].mean())
    summary["total_path_length_mean"] = float(per_episode["path_length"].sum(-1).mean())
    summary["success_by_encounter"] = {
        name: _rate(success[per_episode["encounter"] == code])
        for code, name in ENCOUNTER_NAMES.items()
        if bool((per_episode["encounter"] == code).any())
    }
    return summary
