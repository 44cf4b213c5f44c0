"""The "collision" scenario's step as pure functions over the episode state (compiled by
:class:`~marine_rl.envs.collision.ShipCollisionEnv`; the scenario's rules are in that module's
docstring)."""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

from marine_rl.dynamics.mmg import DELTA, PSI, ControlStep, R, U, V, X, Y, advance
from marine_rl.envs.base import (
    angle_feature,
    changed,
    commands,
    finite_flags,
    goal_reward,
    velocity,
)
from marine_rl.maritime import colregs
from marine_rl.maritime.encounters import (
    fleet_from_uniforms,
    fleet_uniforms,
    mixed_fleet_from_uniforms,
    mixed_fleet_uniforms,
    scale_about_meeting_point,
)
from marine_rl.maritime.scenario_file import ROLES
from marine_rl.maritime.sensing import Sensing, sense
from marine_rl.maritime.widening import (
    ABSENT,
    holding_targets,
    overtaken_ring_ship,
    plain_where,
    slow_ring_ships,
)

#: The episode state of the scenario (env attributes, [B, ...]), what the pure step functions
#: read and return.
EPISODE_FIELDS = (
    "goal",
    "reached",
    "label",
    "role",
    "frozen",
    "stand_on",
    "min_separation",
    "collided",
    "message_in",
    "step_count",
    "rev_limit",
    "scripted",
    "talks",
    "meeting_point",
    "case",
)

HOLD, PID = ROLES["hold"], ROLES["pid"]


class Constants(NamedTuple):
    """The scenario's numbers the step functions use (SI: m, s, rad)."""

    delta_max: float
    L: float
    cruise_speed: float
    n_cruise: float  # rev/s at the cruise speed
    scale: float  # R2 [m], position scale of the observation
    goal_radius: float
    turn_threshold: float  # rad per step
    r_colregs: float
    r_goal: float
    lambda_goal: float
    r_collision: float
    collision_distance: float
    end_on_collision: bool
    max_steps: int
    binary_messages: bool
    cooperative: bool
    ego: bool  # observation frame "ego"
    sensing: Sensing | None
    r_safe_distance: float  # m: the domain of r_safe
    r_safe: float
    scripted: bool  # episodes may have scripted or absent ships (a file, fleet_sizes)
    fleet_sizes: tuple[int, ...] | None  # the mix of fleet sizes
    geometry_scale_max: float  # sampler episodes scaled about P by U[1, this]
    hold_prob: float  # P(a sampler ship but the first holds course, silent)
    hold_episode: bool  # hold_prob draws all ships but the first together, not each alone
    ring_slow_prob: float  # P(a ring ship but the first is slow, arriving at P with the rest)
    ring_overtaking_prob: float  # P(ring ship 1 sails slow ahead of the first on its course)
    plain_prob: float  # P(a sampler episode is the default sampler's, none of the above)
    pid_kp: float  # the scripted "pid" ships' rudder law (the PID baseline's defaults)
    pid_kd: float  # s


def _segment_min_distance(p0: torch.Tensor, p1: torch.Tensor) -> torch.Tensor:
    """Pairwise minimum distance [m] over a step when every ship moves on the straight segment
    from ``p0`` to ``p1`` ``[B, n, 2]`` at constant speed: ``[B, n, n]`` (diagonal = inf)."""
    d0 = p0.unsqueeze(-3) - p0.unsqueeze(-2)  # [B, n, n, 2] = p_j - p_i
    dd = (p1.unsqueeze(-3) - p1.unsqueeze(-2)) - d0
    s = (-(d0 * dd).sum(-1) / (dd * dd).sum(-1).clamp(min=1e-12)).clamp(0.0, 1.0)
    dist = torch.linalg.vector_norm(d0 + s.unsqueeze(-1) * dd, dim=-1)
    n = p0.shape[-2]
    eye = torch.eye(n, device=p0.device, dtype=torch.bool)
    return torch.where(eye, math.inf, dist)


def _position(fields: torch.Tensor) -> torch.Tensor:
    """Positions ``[B, n, 2]`` [m] of field-leading states ``[8, B, n]``."""
    return torch.stack((fields[X], fields[Y]), dim=-1)


def _labels(fields, label, role, frozen):
    """Classify every pair, freeze labels at the onset of risk, release them once opening."""
    pos, vel = _position(fields), velocity(fields)
    speed = torch.linalg.vector_norm(vel, dim=-1)
    encounter, new_role = colregs.classify_pairwise(pos, fields[PSI], speed)
    dcpa, tcpa = colregs.pairwise_cpa(pos, vel)
    risk = colregs.collision_risk(dcpa, tcpa)
    out = colregs.freeze_at_onset(label, role, frozen, encounter, new_role, risk, tcpa <= 0.0)
    return out.encounter, out.role, out.frozen


def _give_way_now(ep: dict) -> torch.Tensor:
    obligated = (ep["role"] == colregs.GIVE_WAY) & (ep["label"] != int(colregs.Encounter.NONE))
    return (ep["frozen"] & obligated).any(-1)


def _goal_geometry(fields, goal):
    """Relative bearing [rad] and distance [m] of each ship's goal: ``[B, n]`` each."""
    rel = goal - _position(fields)
    dist = torch.linalg.vector_norm(rel, dim=-1)
    bearing = colregs.wrap_to_pi(torch.atan2(rel[..., 1], rel[..., 0]) - fields[PSI])
    return bearing, dist


def observe(k: Constants, fields, ep, draws=None) -> dict:
    """The ships' observation, the info entries and the global state (flat keys); ``draws``:
    the noisy sensor's random numbers (:func:`~marine_rl.maritime.sensing.sensing_draws`)."""
    B, n = fields.shape[1:]
    bearing, dist = _goal_geometry(fields, ep["goal"])
    to_p = ep["meeting_point"].unsqueeze(-2) - _position(fields)  # [B, n, 2] earth frame
    if k.ego:
        c, sn = torch.cos(fields[PSI]), torch.sin(fields[PSI])
        frame = (
            (to_p[..., 0] * c + to_p[..., 1] * sn) / k.scale,
            (to_p[..., 1] * c - to_p[..., 0] * sn) / k.scale,
        )
    else:
        frame = (torch.sin(fields[PSI]), torch.cos(fields[PSI]), -to_p[..., 0] / k.scale)
        frame = (*frame, -to_p[..., 1] / k.scale)
    obs = torch.stack(
        (
            fields[DELTA] / k.delta_max,
            angle_feature(torch.atan2(-fields[V], fields[U])),
            *frame,
            dist / k.scale,
            angle_feature(bearing),
            fields[U] / k.cruise_speed,
            fields[V] / k.cruise_speed,
            fields[R] * (k.L / k.cruise_speed),
        ),
        dim=-1,
    )
    if k.sensing is not None:
        seen = sense(
            k.sensing,
            _position(fields),
            fields[PSI],
            velocity(fields),
            k.scale,
            k.cruise_speed,
            draws,
        )
        obs = torch.cat((obs, seen), dim=-1)
    extra = {}
    if k.fleet_sizes is not None:  # absent ships observe nothing
        present = ep["scripted"] != ABSENT
        obs = torch.where(present.unsqueeze(-1), obs, 0.0)
        extra["present"] = present
        extra["message_in"] = torch.where(present.unsqueeze(-1), ep["message_in"], 0.0)
    return {
        "observation": obs,
        "message_in": ep["message_in"],
        "position": _position(fields),
        "heading": fields[PSI],
        "velocity": velocity(fields),
        "goal": ep["goal"],
        "distance": dist,
        "reached": ep["reached"],
        "encounter": ep["label"],
        "role": ep["role"],
        "give_way": _give_way_now(ep),
        "stand_on": ep["stand_on"],
        "rudder": fields[DELTA],
        "yaw_rate": fields[R],
        "min_separation": ep["min_separation"].unsqueeze(-1).expand(B, n),
        "collided": ep["collided"].unsqueeze(-1).expand(B, n),
        "learned": ep["scripted"] == 0,
        "case": ep["case"].unsqueeze(-1).expand(B, n),
        "state": obs.reshape(B, -1),
        **extra,
    }


def _counted_pairs(scripted: torch.Tensor) -> torch.Tensor:
    """Pairs ``[B, n, n]`` the collision checks count: those with a learned ship and no
    absent one."""
    learned, present = scripted == 0, scripted != ABSENT
    either = learned.unsqueeze(-1) | learned.unsqueeze(-2)
    return either & present.unsqueeze(-1) & present.unsqueeze(-2)


def transition(k: Constants, before, fields, ep: dict, message, others, draws=None):
    """One step after the physics (module docstring): the new episode state and the outputs.

    ``before``/``fields``: the ships' states ``[8, B, n]`` before and after the physics;
    ``message [B, n, k]``: what each ship sent; ``others [n, n-1]``: whom each ship hears;
    ``draws``: the noisy sensor's random numbers.
    """
    B, n = fields.shape[1:]
    ep = dict(ep)
    message = message.clamp(-1.0, 1.0)
    if k.binary_messages:
        message = (message > 0).to(message.dtype)
    if k.scripted:
        message = torch.where(ep["talks"].unsqueeze(-1), message, 0.0)
    ep["message_in"] = message[:, others].reshape(B, n, -1)
    ep["step_count"] = ep["step_count"] + 1

    pair_min = _segment_min_distance(_position(before), _position(fields))
    if k.scripted:
        pair_min = torch.where(_counted_pairs(ep["scripted"]), pair_min, math.inf)
    hit = (pair_min < k.collision_distance).any(-1)  # [B, n]
    ep["collided"] = ep["collided"] | hit.any(-1)
    ep["min_separation"] = torch.minimum(ep["min_separation"], pair_min.amin((-1, -2)))
    _, dist = _goal_geometry(fields, ep["goal"])
    reached = ep["reached"] | (dist < k.goal_radius)
    turned = colregs.wrap_to_pi(fields[PSI] - before[PSI])
    starboard = torch.where(turned > k.turn_threshold, k.r_colregs, -k.r_colregs)
    r_colregs = torch.where(_give_way_now(ep), starboard, 0.0)
    r_goal = goal_reward(ep["reached"], reached, dist, k.r_goal, k.lambda_goal)
    per_ship = r_goal + r_colregs - k.r_collision * hit.to(fields.dtype)
    if k.r_safe > 0.0:
        depth = (1.0 - pair_min.amin(-1) / k.r_safe_distance).clamp(min=0.0)
        per_ship = per_ship - k.r_safe * depth
    if k.scripted:
        per_ship = torch.where(ep["scripted"] == 0, per_ship, 0.0)
        reached = reached | (ep["scripted"] != 0)
    ep["reached"] = reached
    ep["label"], ep["role"], ep["frozen"] = _labels(fields, ep["label"], ep["role"], ep["frozen"])

    out = observe(k, fields, ep, draws)
    terminated = reached.all(-1)
    if k.end_on_collision:
        terminated = terminated | ep["collided"]
    truncated = (ep["step_count"] >= k.max_steps) & ~terminated
    out["terminated"], out["truncated"] = terminated.unsqueeze(-1), truncated.unsqueeze(-1)
    out["done"] = out["terminated"] | out["truncated"]
    out["reward"] = per_ship.sum(-1, keepdim=True).unsqueeze(-1).expand(B, n, 1)
    return ep, out


def hold(k: Constants, fields, ep: dict, delta_cmd, n_cmd):
    """The commands after the scenario's overrides: non-cooperative stand-on ships keep δ = 0
    and cruise revolutions; a file's scripted ships hold course (``hold``) or steer for their
    goal with the PID baseline's law δ = K_p·θ − K_d·r (``pid``), at their nominal
    revolutions."""
    cruise = k.n_cruise * ep["rev_limit"]
    if not k.cooperative:
        delta_cmd = torch.where(ep["stand_on"], 0.0, delta_cmd)
        n_cmd = torch.where(ep["stand_on"], cruise, n_cmd)
    if k.scripted:
        bearing, _ = _goal_geometry(fields, ep["goal"])
        pid = (k.pid_kp * bearing - k.pid_kd * fields[R]).clamp(-k.delta_max, k.delta_max)
        role = ep["scripted"]  # hold and absent ships: δ = 0
        delta_cmd = torch.where(role == PID, pid, torch.where(role != 0, 0.0, delta_cmd))
        n_cmd = torch.where(role != 0, cruise, n_cmd)
    return delta_cmd, n_cmd


def fused_step(k: Constants, physics: ControlStep, fields, ep: dict, action, others, draws):
    """The whole step (``fused_step``): ``action [B, n, 2 + k]`` to commands, the physics, then
    :func:`transition`; with the action's finite flag."""
    delta_cmd, n_cmd = commands(physics, action[..., :2], ep["rev_limit"])
    delta_cmd, n_cmd = hold(k, fields, ep, delta_cmd, n_cmd)
    after = advance(physics, fields, delta_cmd, n_cmd)
    new, out = transition(k, fields, after, ep, action[..., 2:], others, draws)
    return after, changed(ep, new), out, finite_flags(action)


def _file_episodes(cases: dict, u: torch.Tensor, fraction: float, jitter: float, sample: dict):
    """``sample`` (the sampler's episodes, ``[B, ...]``) with the file's cases where drawn.

    ``u [2 + n, B]`` uniforms: which case, whether from the file, each ship's heading jitter;
    with ``fraction`` 1 env b plays case b mod C. ``jitter`` [rad] applies to learned ships.
    """
    C = cases["heading"].shape[0]
    B, n = sample["heading"].shape
    if fraction >= 1.0:
        case = torch.arange(B, device=u.device) % C
        use = torch.ones(B, dtype=torch.bool, device=u.device)
    else:
        case = (u[0] * C).long().clamp(max=C - 1)
        use = u[1] < fraction
    out = {key: value[case] for key, value in cases.items()}
    learned = out["scripted"] == 0
    out["heading"] = out["heading"] + torch.where(learned, jitter * (2 * u[2:].T - 1), 0.0)
    sampler = {  # the sampler's roles: all learned and talking, unless fleet_sizes set them
        "scripted": sample.get("scripted", torch.zeros(B, n, dtype=torch.long, device=u.device)),
        "talks": sample.get("talks", torch.ones(B, n, dtype=torch.bool, device=u.device)),
    }
    merged = {}
    for key, value in out.items():
        other = sample.get(key, sampler.get(key))
        where = use.view(B, *([1] * (value.dim() - 1)))
        merged[key] = torch.where(where, value, other)
    merged["case"] = torch.where(use, case, -1)
    return {**sample, **merged}


def restart(k: Constants, cfg, speed: float, uniforms, mask, fields, ep: dict, file, draws):
    """New episodes from ``uniforms [(1 +) fleet_uniforms(n) (+ n) (+ 3) (+ 1) (+ n) (+ 2 + n),
    B]`` in the envs of ``mask [B]``: with ``k.plain_prob`` > 0 first one for whether the
    episode is plain (the default sampler's: even ring bearings and none of the options
    below), then the sampler's, then with ``k.ring_slow_prob`` > 0 one per ship
    for its speed, with ``k.ring_overtaking_prob`` > 0 three for ship 1's overtaken course,
    with ``k.geometry_scale_max`` > 1 one for the scale, with ``k.hold_prob``
    > 0 one per ship for its role (the first for all with ``k.hold_episode``); ``file``:
    None, or (case tensors, fraction, heading jitter [rad]) of a scenario file, whose draws are
    the last 2 + n uniforms; ``draws``: the noisy sensor's.

    Every env's episode is drawn (cheap in one fused kernel) and merged where ``mask``.
    """
    B, n = fields.shape[1:]
    ep = dict(ep)
    plain = None
    if k.plain_prob > 0.0:
        plain, uniforms = uniforms[0] < k.plain_prob, uniforms[1:]
    if k.fleet_sizes is None:
        n_sampler = fleet_uniforms(n)
        sample = fleet_from_uniforms(cfg, n, speed, uniforms[:n_sampler], even=plain)
    else:
        n_sampler = mixed_fleet_uniforms(n)
        sample = mixed_fleet_from_uniforms(
            cfg, n, k.fleet_sizes, speed, uniforms[:n_sampler], even=plain
        )
        present = sample.pop("present")
        sample["scripted"], sample["talks"] = torch.where(present, 0, ABSENT), present
    base = sample
    if k.ring_slow_prob > 0.0:
        u_slow = uniforms[n_sampler : n_sampler + n].T
        sample = slow_ring_ships(sample, u_slow, k.ring_slow_prob, cfg)
        n_sampler += n
    if k.ring_overtaking_prob > 0.0:
        u_ahead = uniforms[n_sampler : n_sampler + 3].T
        sample = overtaken_ring_ship(sample, u_ahead, k.ring_overtaking_prob, cfg)
        n_sampler += 3
    if k.geometry_scale_max > 1.0:
        sample = scale_about_meeting_point(sample, uniforms[n_sampler], k.geometry_scale_max)
        n_sampler += 1
    if k.hold_prob > 0.0:
        u_hold = uniforms[n_sampler : n_sampler + n].T
        u_hold = u_hold[:, :1].expand_as(u_hold) if k.hold_episode else u_hold
        sample = holding_targets(sample, u_hold, k.hold_prob)
        n_sampler += n
    if plain is not None:
        sample = plain_where(plain, base, sample)
    if file is not None:
        sample = _file_episodes(file[0], uniforms[n_sampler:], file[1], file[2], sample)
        ep["case"] = torch.where(mask, sample["case"], ep["case"])
    if k.scripted:
        ep["scripted"] = torch.where(mask.view(B, 1), sample["scripted"], ep["scripted"])
        ep["talks"] = torch.where(mask.view(B, 1), sample["talks"], ep["talks"])
    point = sample["meeting_point"]
    m1, m2, m3 = mask.view(B, 1), mask.view(B, 1, 1), mask.view(1, B, 1)
    ep["meeting_point"] = torch.where(m1, point, ep["meeting_point"])
    zero = torch.zeros_like(sample["heading"])
    fresh = torch.stack(
        (
            sample["position"][..., 0],
            sample["position"][..., 1],
            sample["heading"],
            sample["speed"],
            zero,
            zero,
            zero,
            (k.n_cruise / k.cruise_speed) * sample["speed"],
        )
    )
    fields = torch.where(m3, fresh, fields)
    ep["goal"] = torch.where(m2, sample["goal"], ep["goal"])
    ep["rev_limit"] = torch.where(m1, sample["rev_fraction"], ep["rev_limit"])
    ep["reached"] = ep["reached"] & ~m1
    ep["collided"] = ep["collided"] & ~mask
    ep["message_in"] = torch.where(m2, 0.0, ep["message_in"])
    ep["step_count"] = torch.where(mask, 0, ep["step_count"])
    p = _position(fields)
    gaps = torch.linalg.vector_norm(p.unsqueeze(-3) - p.unsqueeze(-2), dim=-1)
    eye = torch.eye(n, device=fields.device, dtype=torch.bool)
    gaps = torch.where(eye, math.inf, gaps)
    if k.scripted:
        gaps = torch.where(_counted_pairs(ep["scripted"]), gaps, math.inf)
    first_gap = gaps.amin((-1, -2))
    ep["min_separation"] = torch.where(mask, first_gap, ep["min_separation"])
    ep["label"], ep["role"], ep["frozen"] = _labels(
        fields, ep["label"], ep["role"], ep["frozen"] & ~m2
    )
    gives_way = (ep["role"] == colregs.GIVE_WAY) & (ep["label"] != int(colregs.Encounter.NONE))
    head_on = (ep["label"] == int(colregs.Encounter.HEAD_ON)).any(-1)
    second = torch.arange(n, device=fields.device) == 1
    stand_on = ~gives_way.any(-1) | (head_on & second)
    ep["stand_on"] = torch.where(m1, stand_on, ep["stand_on"])
    if k.scripted:  # scripted ships have no goal to reach
        ep["reached"] = ep["reached"] | (m1 & (ep["scripted"] != 0))
    out = observe(k, fields, ep, draws)
    no = torch.zeros_like(mask).unsqueeze(-1)
    out["terminated"], out["truncated"], out["done"] = no, no, no
    return fields, ep, out
