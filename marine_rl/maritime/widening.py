"""The collision sampler's widening options (``scenario.ring_slow_prob``,
``ring_overtaking_prob``, ``hold_prob``, ``plain_prob``) as pure tensor functions on a sample:
a dict of :class:`~marine_rl.maritime.encounters.EncounterSample` fields ``[B, n, ...]`` with
the meeting point P at the origin, positions and distances in m, headings in rad."""

from __future__ import annotations

import math

import torch

from marine_rl.maritime import colregs
from marine_rl.maritime.encounters import overtaking_goal_beyond
from marine_rl.maritime.scenario_file import ROLES

HOLD = ROLES["hold"]
ABSENT = 3  # a ship not in this episode's fleet (scenario.fleet_sizes)


def holding_targets(sample: dict, u: torch.Tensor, prob: float) -> dict:
    """``sample`` with every present ship but the first made a ``hold`` ship (course and speed
    held, silent) where ``u [B, n]`` < ``prob``."""
    B, n = sample["heading"].shape
    learned = torch.zeros(B, n, dtype=torch.long, device=u.device)
    scripted = sample.get("scripted", learned)
    talks = sample.get("talks", torch.ones(B, n, dtype=torch.bool, device=u.device))
    target = torch.arange(n, device=u.device) >= 1
    hold = (u < prob) & target & (scripted == 0)
    return {**sample, "scripted": torch.where(hold, HOLD, scripted), "talks": talks & ~hold}


def slow_ring_ships(sample: dict, u: torch.Tensor, prob: float, cfg) -> dict:
    """``sample`` (P at the origin) with each ship but the first of a ring episode (more than
    two ships present) made slow where ``u [B, n]`` < ``prob``: speed and revolutions × ρ,
    ρ = ρ_min + (ρ_max − ρ_min)·u/prob from ``cfg.overtaken_speed_ratio_min/max``, its start
    ρ times as far from P on the same bearing (it reaches P with the others, Imazu's slow
    targets), its goal still ``cfg.goal_distance`` beyond P."""
    B, n = sample["heading"].shape
    scripted = sample.get("scripted", torch.zeros(B, n, dtype=torch.long, device=u.device))
    ring = (scripted != ABSENT).sum(-1, keepdim=True) > 2
    target = torch.arange(n, device=u.device) >= 1
    slow = (u < prob) & target & ring & (scripted != ABSENT)
    low, high = cfg.overtaken_speed_ratio_min, cfg.overtaken_speed_ratio_max
    ratio = torch.where(slow, low + (high - low) * u / prob, 1.0)
    beyond = cfg.goal_distance * colregs.heading_vector(sample["heading"])
    return {
        **sample,
        "position": sample["position"] * ratio.unsqueeze(-1),
        "goal": (sample["goal"] - beyond) * ratio.unsqueeze(-1) + beyond,
        "radius": sample["radius"] * ratio,
        "speed": sample["speed"] * ratio,
        "rev_fraction": sample["rev_fraction"] * ratio,
    }


def overtaken_ring_ship(sample: dict, u: torch.Tensor, prob: float, cfg) -> dict:
    """``sample`` (P at the origin) with ship 1 of a ring episode (more than two ships
    present) moved ahead of the first ship where ``u[:, 0]`` < ``prob`` (``u [B, 3]``): on the
    first ship's bearing turned by δ = ±``cfg.overtaking_course_jitter_deg``·(2u₂ − 1) about
    P, heading the first ship's + δ, speed and revolutions × ρ = ρ_min + (ρ_max − ρ_min)·u₁
    (``cfg.overtaken_speed_ratio_min/max``) and ρ times as far from P, so that the first ship
    comes up on it from astern as both reach P with the rest; goals as the two-ship
    overtaking's: ρ·``goal_distance`` beyond P for ship 1, and with ``overtaking_goal_gap`` the
    first ship's that far beyond it (at least ``goal_distance``)."""
    B, n = sample["heading"].shape
    present = sample.get("scripted", torch.zeros(B, n, dtype=torch.long, device=u.device)) != ABSENT
    move = (u[:, :1] < prob) & (present.sum(-1, keepdim=True) > 2)  # [B, 1]
    low, high = cfg.overtaken_speed_ratio_min, cfg.overtaken_speed_ratio_max
    rho = low + (high - low) * u[:, 1]
    delta = math.radians(cfg.overtaking_course_jitter_deg) * (2 * u[:, 2] - 1)
    r0, psi0 = sample["radius"][:, 0], sample["heading"][:, 0]
    bearing = torch.atan2(sample["position"][:, 0, 1], sample["position"][:, 0, 0]) + delta
    heading1 = colregs.wrap_to_pi(psi0 + delta)
    goal0 = sample["goal"][:, 0]
    if cfg.overtaking_goal_gap is not None:  # the first ship's goal past the overtaken one's
        beyond = overtaking_goal_beyond(cfg, rho)
        goal0 = sample["position"][:, 0] + (r0 + beyond).unsqueeze(-1) * colregs.heading_vector(
            psi0
        )
    position1 = (rho * r0).unsqueeze(-1) * colregs.heading_vector(bearing)
    goal1 = position1 + (rho * (r0 + cfg.goal_distance)).unsqueeze(-1) * colregs.heading_vector(
        heading1
    )
    new = {  # ships 0 and 1 where moved: [B, 2, ...]
        "position": (sample["position"][:, 0], position1),
        "heading": (psi0, heading1),
        "radius": (r0, rho * r0),
        "speed": (sample["speed"][:, 0], sample["speed"][:, 0] * rho),
        "rev_fraction": (sample["rev_fraction"][:, 0], sample["rev_fraction"][:, 0] * rho),
        "goal": (goal0, goal1),
    }
    out = dict(sample)
    for key, (first, second) in new.items():
        head = torch.stack((first, second), dim=1)
        old = sample[key]
        where = move.view(B, 1, *([1] * (old.dim() - 2)))
        out[key] = torch.cat((torch.where(where, head, old[:, :2]), old[:, 2:]), dim=1)
    return out


def plain_where(plain: torch.Tensor, base: dict, widened: dict) -> dict:
    """The episodes of ``base`` where ``plain [B]``, of ``widened`` elsewhere (every field of
    ``widened``; a base without roles has every ship learned and talking)."""
    B, n = base["heading"].shape
    roles = {
        "scripted": torch.zeros(B, n, dtype=torch.long, device=plain.device),
        "talks": torch.ones(B, n, dtype=torch.bool, device=plain.device),
    }
    out = {}
    for key, value in widened.items():
        where = plain.view(B, *([1] * (value.dim() - 1)))
        out[key] = torch.where(where, base.get(key, roles.get(key)), value)
    return out
