"""COLREGs geometry as pure, batched torch functions (COLREGs 1972, Rules 8(b) and 13–15).

Conventions: SI units (m, s, rad); earth frame x north, y east; heading ψ clockwise from north, so
a ship at heading ψ and speed U moves with velocity U·(cos ψ, sin ψ) in (x, y). Every function
broadcasts over arbitrary leading dims and works on any float dtype and device.

Encounter classification (Rules 13–15) is computed from dot and cross products of the unit heading
vectors and the line of sight, each formula evaluated identically for the two ships, so that
``classify_encounter(a, b)`` and ``classify_encounter(b, a)`` agree bit for bit (pair
reconciliation by construction: the two ships of a pair never disagree on its label):

- overtaking: one ship lies more than ``overtaking_abaft`` (22.5°) abaft the other's beam (Rule 13,
  sternlight sector 135°), and they are closing; the ship astern gives way;
- head-on: each ship sees the other within ``head_on_bearing`` (±6°, masthead lights in line) of
  right ahead, with relative course within ``head_on_course`` of reciprocal (Rule 14); both give
  way;
- crossing: every other closing pair (Rule 15); the ship that has the other on its own starboard
  side gives way. If both (or neither) see the other on the same side — only possible when the
  pair is not on an exact collision course — the tie is broken by the relative course: ship a
  gives way iff ``h_a × h_b < 0`` (ship b crosses a's bow from starboard), which is exactly the
  bearing rule on every collision course. The fully symmetric remainder (exactly reciprocal
  courses, equal bearings) is labelled head-on.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import torch
from torch import Tensor

#: Rule 14(b) "ahead or nearly ahead": masthead lights in line, commonly taken as ±6° [rad].
HEAD_ON_BEARING = math.radians(6.0)
#: Reciprocal-course tolerance for head-on [rad]; 2 × 6° is implied by the two bearing tests.
HEAD_ON_COURSE = math.radians(12.0)
#: Rule 13 "more than 22.5° abaft her beam" (sidelight / sternlight boundary 112.5°) [rad].
OVERTAKING_ABAFT = math.radians(22.5)
#: Rule 8(b) "readily apparent" course alteration: the lower end of the usual 15–30° reading [rad].
READILY_APPARENT_TURN = math.radians(15.0)
#: Risk gate, TUD_RL's 0.75 nm / 15 min (KVLCC2, L = 320 m) Froude-scaled to L = 7 m [m], [s].
RISK_DCPA = 30.0
RISK_TCPA = 130.0


class Encounter(IntEnum):
    """Encounter type code of a pair (stored as ``torch.long``)."""

    NONE = 0
    HEAD_ON = 1
    CROSSING = 2
    OVERTAKING = 3


#: Role codes (``torch.long``): 1 give-way; 0 stand-on, or no obligation when the type is NONE.
GIVE_WAY = 1
STAND_ON = 0


class PairLabel(NamedTuple):
    """Classification of a pair: type code and each ship's role, all of the broadcast shape."""

    encounter: Tensor
    role_a: Tensor
    role_b: Tensor


class FrozenLabel(NamedTuple):
    """State of :func:`freeze_at_onset`: label and role in force, frozen flag, onset flag."""

    encounter: Tensor
    role: Tensor
    frozen: Tensor
    onset: Tensor


class Compliance(NamedTuple):
    """Output of :func:`colregs_compliance`.

    ``compliant[..., i, j]``: ship i met its give-way duty towards ship j (False where it had none);
    ``obligated[..., i, j]``: ship i was give-way towards j; ``ship_compliant[..., i]``: ship i met
    every duty it had (True when it had none); ``ship_obligated[..., i]``: it had at least one.
    """

    compliant: Tensor
    obligated: Tensor
    ship_compliant: Tensor
    ship_obligated: Tensor


# ------------------------------------------------------------------------------------------------
# Angles and basic geometry
# ------------------------------------------------------------------------------------------------


def wrap_to_pi(angle: Tensor) -> Tensor:
    """Wrap an angle [rad] to (−π, π]."""
    return math.pi - torch.remainder(math.pi - angle, 2.0 * math.pi)


def heading_vector(heading: Tensor) -> Tensor:
    """Unit vector (cos ψ, sin ψ) in (x north, y east) of a heading [rad]; shape ``[..., 2]``."""
    return torch.stack((torch.cos(heading), torch.sin(heading)), dim=-1)


def _cross(u: Tensor, v: Tensor) -> Tensor:
    """z-component u_x v_y − u_y v_x; > 0 when v points to the starboard side of u."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _dot(u: Tensor, v: Tensor) -> Tensor:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def relative_bearing(own_pos: Tensor, own_heading: Tensor, other_pos: Tensor) -> Tensor:
    """Bearing of ``other`` from ``own`` relative to own heading [rad] in (−π, π].

    Positive means the other ship is on the starboard side. Positions ``[..., 2]`` [m], heading
    ``[...]`` [rad]. Coincident positions give ``wrap(−ψ)`` (no NaN).
    """
    d = other_pos - own_pos
    absolute = torch.atan2(d[..., 1], d[..., 0])
    return wrap_to_pi(absolute - own_heading)


def relative_course(own_heading: Tensor, other_heading: Tensor) -> Tensor:
    """Course of the other ship relative to own course, ``wrap(ψ_other − ψ_own)`` [rad]."""
    return wrap_to_pi(other_heading - own_heading)


def cpa(
    pos_a: Tensor, vel_a: Tensor, pos_b: Tensor, vel_b: Tensor, *, eps: float = 1e-12
) -> tuple[Tensor, Tensor]:
    """Closest point of approach of two ships in straight-line motion.

    Positions ``[..., 2]`` [m], velocities ``[..., 2]`` [m/s] (course over ground). Returns
    ``(dcpa [m], tcpa [s])`` of the broadcast shape. TCPA is clamped to ≥ 0: a pair already past
    CPA (diverging) has TCPA 0 and DCPA equal to the current distance; a relative velocity with
    ``|v_r|² ≤ eps`` [m²/s²] (parallel courses at equal speed) gives TCPA 0 and DCPA = separation,
    without NaN.
    """
    p = pos_b - pos_a
    v = vel_b - vel_a
    vv = _dot(v, v)
    moving = vv > eps
    tcpa = torch.where(moving, -_dot(p, v) / torch.where(moving, vv, torch.ones_like(vv)), 0.0)
    tcpa = tcpa.clamp(min=0.0)
    dcpa = torch.linalg.vector_norm(p + v * tcpa.unsqueeze(-1), dim=-1)
    return dcpa, tcpa


def pairwise_cpa(position: Tensor, velocity: Tensor) -> tuple[Tensor, Tensor]:
    """:func:`cpa` over all ordered pairs of ``n`` ships: ``[..., n, 2]`` → ``[..., n, n]``.

    Entry ``[..., i, j]`` is the CPA of ship j as seen from ship i (symmetric).
    """
    pos_i, pos_j = position.unsqueeze(-2), position.unsqueeze(-3)
    return cpa(pos_i, velocity.unsqueeze(-2), pos_j, velocity.unsqueeze(-3))


def collision_risk(
    dcpa: Tensor, tcpa: Tensor, *, dcpa_max: float = RISK_DCPA, tcpa_max: float = RISK_TCPA
) -> Tensor:
    """Risk gate: ``dcpa < dcpa_max`` [m] and ``0 ≤ tcpa ≤ tcpa_max`` [s] (bool)."""
    return (dcpa < dcpa_max) & (tcpa >= 0.0) & (tcpa <= tcpa_max)


# ------------------------------------------------------------------------------------------------
# Encounter classification
# ------------------------------------------------------------------------------------------------


def classify_encounter(
    pos_a: Tensor,
    heading_a: Tensor,
    pos_b: Tensor,
    heading_b: Tensor,
    speed_a: Tensor | float | None = None,
    speed_b: Tensor | float | None = None,
    *,
    head_on_bearing: float = HEAD_ON_BEARING,
    head_on_course: float = HEAD_ON_COURSE,
    overtaking_abaft: float = OVERTAKING_ABAFT,
    max_range: float = math.inf,
) -> PairLabel:
    """COLREGs encounter type of the pair (a, b) and the role of each ship (module docstring).

    Positions ``[..., 2]`` [m], headings ``[...]`` [rad], speeds [m/s] along the heading. With
    speeds given, only closing pairs (range rate < 0) are classified; without them the test is
    purely geometric (the ship astern is assumed to be the faster one). Pairs farther apart than
    ``max_range`` [m], coincident pairs and non-closing pairs are ``Encounter.NONE``. Angles in rad.

    Returns ``PairLabel(encounter, role_a, role_b)`` (``torch.long``, broadcast shape): role 1 =
    give-way; head-on both 1; crossing and overtaking exactly one 1; NONE both 0.
    """
    p = pos_b - pos_a
    h_a = heading_vector(heading_a)
    h_b = heading_vector(heading_b)
    p, h_a, h_b = torch.broadcast_tensors(p, h_a, h_b)
    minus_p = -p
    dist = torch.linalg.vector_norm(p, dim=-1)

    ahead_a = _dot(h_a, p)  # > 0: b is forward of a's beam
    ahead_b = _dot(h_b, minus_p)  # > 0: a is forward of b's beam
    side_a = _cross(h_a, p)  # > 0: b is on a's starboard side
    side_b = _cross(h_b, minus_p)  # > 0: a is on b's starboard side
    cos_course = _dot(h_a, h_b)
    cross_course = _cross(h_a, h_b)  # sin(ψ_b − ψ_a)

    valid = (dist > 0.0) & (dist <= max_range)
    if (speed_a is None) != (speed_b is None):
        raise ValueError("classify_encounter: give both speed_a and speed_b, or neither")
    if speed_a is not None:
        u_a = torch.as_tensor(speed_a, dtype=p.dtype, device=p.device)
        u_b = torch.as_tensor(speed_b, dtype=p.dtype, device=p.device)
        # range rate · dist = p·(v_b − v_a) = −(u_a·ahead_a + u_b·ahead_b): closing when > 0 here
        valid = valid & (u_a * ahead_a + u_b * ahead_b > 0.0)

    stern_cos = math.cos(0.5 * math.pi + overtaking_abaft) * dist
    a_astern_of_b = ahead_b < stern_cos
    b_astern_of_a = ahead_a < stern_cos
    overtaking = valid & (a_astern_of_b ^ b_astern_of_a)
    forward = valid & ~a_astern_of_b & ~b_astern_of_a

    bow_cos = math.cos(head_on_bearing) * dist
    head_on_geom = (
        (ahead_a >= bow_cos) & (ahead_b >= bow_cos) & (cos_course <= -math.cos(head_on_course))
    )
    a_side_rule = (side_a > 0.0) & (side_b < 0.0)
    b_side_rule = (side_a < 0.0) & (side_b > 0.0)
    tie = ~a_side_rule & ~b_side_rule
    give_a = a_side_rule | (tie & (cross_course < 0.0))
    give_b = b_side_rule | (tie & (cross_course > 0.0))
    symmetric = tie & (cross_course == 0.0)

    head_on = forward & (head_on_geom | symmetric)
    crossing = forward & ~head_on

    encounter = torch.full(dist.shape, int(Encounter.NONE), dtype=torch.long, device=p.device)
    encounter = torch.where(head_on, int(Encounter.HEAD_ON), encounter)
    encounter = torch.where(crossing, int(Encounter.CROSSING), encounter)
    encounter = torch.where(overtaking, int(Encounter.OVERTAKING), encounter)

    role_a = head_on | (crossing & give_a) | (overtaking & a_astern_of_b)
    role_b = head_on | (crossing & give_b) | (overtaking & b_astern_of_a)
    return PairLabel(encounter, role_a.long(), role_b.long())


def classify_pairwise(
    position: Tensor, heading: Tensor, speed: Tensor | None = None, **kwargs: float
) -> tuple[Tensor, Tensor]:
    """:func:`classify_encounter` over all ordered pairs of ``n`` ships, without loops.

    ``position [..., n, 2]`` [m], ``heading [..., n]`` [rad], ``speed [..., n]`` [m/s] or None;
    keyword thresholds as in :func:`classify_encounter`. Returns ``(encounter, role)``, both
    ``[..., n, n]`` long: ``encounter`` is symmetric, ``role[..., i, j]`` is ship i's role towards
    ship j (1 give-way). The diagonal is NONE / 0.
    """
    sp_i = None if speed is None else speed.unsqueeze(-1)
    sp_j = None if speed is None else speed.unsqueeze(-2)
    label = classify_encounter(
        position.unsqueeze(-2),
        heading.unsqueeze(-1),
        position.unsqueeze(-3),
        heading.unsqueeze(-2),
        sp_i,
        sp_j,
        **kwargs,
    )
    return label.encounter, label.role_a


def freeze_at_onset(
    prev_encounter: Tensor,
    prev_role: Tensor,
    prev_frozen: Tensor,
    new_encounter: Tensor,
    new_role: Tensor,
    risk_now: Tensor,
    release: Tensor,
) -> FrozenLabel:
    """One step of label freezing at the onset of risk, stateless: the caller keeps the state.

    A frozen label is kept until ``release`` (typically: the pair has passed CPA and is opening,
    e.g. not closing). An unfrozen pair freezes the current label at the onset of ``risk_now``
    (e.g. :func:`collision_risk`) unless that label is NONE. While unfrozen, the current label is
    passed through. All arguments broadcast (e.g. ``[..., n, n]``); ``onset`` marks the steps where
    a new label froze, so the caller can capture other quantities (heading at onset) with it.
    """
    keep = prev_frozen & ~release
    onset = ~keep & risk_now & (new_encounter != int(Encounter.NONE))
    encounter = torch.where(keep, prev_encounter, new_encounter)
    role = torch.where(keep, prev_role, new_role)
    return FrozenLabel(encounter, role, keep | onset, onset)


# ------------------------------------------------------------------------------------------------
# Compliance over trajectories (episode metrics)
# ------------------------------------------------------------------------------------------------


def _gather_time(x: Tensor, t_index: Tensor) -> Tensor:
    """``x [..., T, n, n, *f]`` at ``t_index [..., n, n]`` → ``[..., n, n, *f]``."""
    n_feat = x.dim() - t_index.dim() - 1
    t_dim = t_index.dim() - 2
    idx = t_index.unsqueeze(t_dim)
    for _ in range(n_feat):
        idx = idx.unsqueeze(-1)
    idx = idx.expand(*x.shape[:t_dim], 1, *x.shape[t_dim + 1 :])
    return torch.gather(x, t_dim, idx).squeeze(t_dim)


def _pair_expand(position: Tensor) -> tuple[Tensor, Tensor]:
    """``[..., T, n, 2]`` → own ``[..., T, n, 1, 2]`` and other ``[..., T, 1, n, 2]``."""
    return position.unsqueeze(-2), position.unsqueeze(-3)


def unwrap_heading(heading: Tensor) -> Tensor:
    """Continuous heading over time ``[..., T, n]`` [rad] (steps assumed below π per sample)."""
    steps = wrap_to_pi(heading[..., 1:, :] - heading[..., :-1, :])
    return torch.cat((heading[..., :1, :], heading[..., :1, :] + steps.cumsum(dim=-2)), dim=-2)


def closest_approach(position: Tensor, valid: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """Minimum distance of each pair over a trajectory, and when it occurs.

    ``position [..., T, n, 2]`` [m], optional ``valid [..., T]`` (bool, steps that count).
    Returns ``(min_distance [..., n, n] [m], t_index [..., n, n] long)``; the diagonal is +inf.
    """
    own, other = _pair_expand(position)
    dist = torch.linalg.vector_norm(other - own, dim=-1)  # [..., T, n, n]
    n = position.shape[-2]
    eye = torch.eye(n, dtype=torch.bool, device=position.device)
    mask = eye.expand_as(dist)
    if valid is not None:
        mask = mask | ~valid[..., None, None]
    dist = torch.where(mask, math.inf, dist)
    min_dist, t_index = dist.min(dim=-3)
    return min_dist, t_index


def heading_change(heading: Tensor, start_index: Tensor) -> Tensor:
    """Heading change of ship i since ``start_index[..., i, j]``, unwrapped [rad], > 0 starboard.

    ``heading [..., T, n]``, ``start_index [..., n, n]`` long → ``[..., T, n, n]``.
    """
    psi = unwrap_heading(heading)
    n = heading.shape[-1]
    psi_pair = psi.unsqueeze(-1).expand(*psi.shape, n)  # [..., T, n(i), n(j)]
    start = _gather_time(psi_pair, start_index)
    return psi_pair - start.unsqueeze(-3)


def _window(t_len: int, start: Tensor, end: Tensor, valid: Tensor | None) -> Tensor:
    """Bool ``[..., T, n, n]``: start ≤ t ≤ end (and valid)."""
    t = torch.arange(t_len, device=start.device).view(t_len, 1, 1)
    win = (t >= start.unsqueeze(-3)) & (t <= end.unsqueeze(-3))
    if valid is not None:
        win = win & valid[..., None, None]
    return win


def turned_to_starboard(
    heading: Tensor,
    start_index: Tensor,
    end_index: Tensor,
    *,
    min_change: float = READILY_APPARENT_TURN,
    valid: Tensor | None = None,
) -> Tensor:
    """Whether ship i's heading rose by at least ``min_change`` [rad] to starboard at some step
    in ``[start_index, end_index]`` (e.g. onset to CPA of pair (i, j)), relative to its heading at
    ``start_index``. ``heading [..., T, n]``, indices ``[..., n, n]`` → bool ``[..., n, n]``.
    """
    change = heading_change(heading, start_index)
    win = _window(heading.shape[-2], start_index, end_index, valid)
    best = torch.where(win, change, -math.inf).amax(dim=-3)
    return best >= min_change


def max_abs_heading_change(
    heading: Tensor, start_index: Tensor, end_index: Tensor, *, valid: Tensor | None = None
) -> Tensor:
    """Largest |heading change| [rad] of ship i in ``[start_index, end_index]``: ``[..., n, n]``."""
    change = heading_change(heading, start_index).abs()
    win = _window(heading.shape[-2], start_index, end_index, valid)
    return torch.where(win, change, 0.0).amax(dim=-3)


def passing_side(position: Tensor, heading: Tensor, t_index: Tensor) -> Tensor:
    """Side on which ship j lies from ship i at step ``t_index[..., i, j]`` (e.g. CPA).

    Returns ``h_i × (p_j − p_i)`` [m] ``[..., n, n]``: > 0 starboard, < 0 port. Head-on is passed
    port-to-port when both entries of the pair are < 0.
    """
    own, other = _pair_expand(position)
    rel = _gather_time(other - own, t_index)  # [..., n, n, 2]
    h = heading_vector(heading).unsqueeze(-2)  # [..., T, n, 1, 2]
    n = heading.shape[-1]
    h_own = _gather_time(h.expand(*h.shape[:-3], n, n, 2), t_index)
    return _cross(h_own, rel)


def passed_astern(position: Tensor, heading: Tensor, t_index: Tensor) -> Tensor:
    """Whether ship i was abaft ship j's beam at step ``t_index[..., i, j]``:
    ``(p_i − p_j)·h_j < 0`` (crossing give-way passes astern, Rule 15). Bool ``[..., n, n]``.
    """
    own, other = _pair_expand(position)
    rel = _gather_time(own - other, t_index)  # p_i − p_j
    h = heading_vector(heading).unsqueeze(-3)  # [..., T, 1, n, 2]: h_j
    n = heading.shape[-1]
    h_other = _gather_time(h.expand(*h.shape[:-3], n, n, 2), t_index)
    return _dot(rel, h_other) < 0.0


def colregs_compliance(
    position: Tensor,
    heading: Tensor,
    encounter: Tensor,
    role: Tensor,
    start_index: Tensor | None = None,
    valid: Tensor | None = None,
    *,
    min_change: float = READILY_APPARENT_TURN,
    overtaking_either_side: bool = True,
) -> Compliance:
    """COLREGs compliance of give-way ships over an episode (Rules 8(b), 13–15).

    ``position [..., T, n, 2]`` [m], ``heading [..., T, n]`` [rad], ``encounter`` and ``role``
    ``[..., n, n]`` (frozen labels, e.g. from :func:`freeze_at_onset`), ``start_index [..., n, n]``
    (onset step; default 0), ``valid [..., T]`` (steps that count). Ship i, give-way towards j, is
    compliant if between onset and CPA it turned to starboard by ``min_change`` [rad] and
    head-on: passed port-to-port; crossing: passed astern of j; overtaking: any side (a readily
    apparent turn to either side counts, unless ``overtaking_either_side`` is False).
    """
    n = position.shape[-2]
    if start_index is None:
        start_index = torch.zeros(encounter.shape, dtype=torch.long, device=position.device)
    start_index = start_index.expand(encounter.shape)
    _, t_cpa = closest_approach(position, valid)
    starboard = turned_to_starboard(heading, start_index, t_cpa, min_change=min_change, valid=valid)
    if overtaking_either_side:
        any_side = max_abs_heading_change(heading, start_index, t_cpa, valid=valid) >= min_change
    else:
        any_side = starboard
    side = passing_side(position, heading, t_cpa)
    port_to_port = (side < 0.0) & (side.transpose(-1, -2) < 0.0)
    astern = passed_astern(position, heading, t_cpa)

    obligated = (role == GIVE_WAY) & (encounter != int(Encounter.NONE))
    eye = torch.eye(n, dtype=torch.bool, device=position.device)
    obligated = obligated & ~eye
    head_on_ok = (encounter == int(Encounter.HEAD_ON)) & starboard & port_to_port
    crossing_ok = (encounter == int(Encounter.CROSSING)) & starboard & astern
    overtaking_ok = (encounter == int(Encounter.OVERTAKING)) & any_side
    compliant = obligated & (head_on_ok | crossing_ok | overtaking_ok)
    ship_compliant = (compliant | ~obligated).all(dim=-1)
    return Compliance(compliant, obligated, ship_compliant, obligated.any(dim=-1))
