"""Encounter sampler of the "collision" scenario (paper §4.2 and Fig. 4b, d).

Two ships start between the circles of radii R1 < R2 around the meeting point P (the origin),
heading so that their straight-line courses pass P (within ``heading_jitter_deg``); goals lie
beyond P along each course. The encounter type is drawn with the configured weights:

- head-on: reciprocal courses (± ``head_on_jitter_deg``);
- crossing: relative course ±[``crossing_course_min_deg``, ``crossing_course_max_deg``], both
  signs, so ship 0 meets ship 1 from starboard (ship 0 gives way) and from port equally often;
- overtaking: same course (± ``overtaking_course_jitter_deg``); the overtaken ship sails at a
  fraction ρ of the cruise speed and starts at ρ·R of the overtaking ship's distance R, so both
  reach P together and the faster ship comes up on the slower one from astern.

Distances: with equal speeds, ships at R_a and R_b on courses meeting at P at relative course C
pass at |R_a − R_b|·|cos(C/2)| when they sail straight. So that straight sailing collides in most
episodes, R_b − R_a is drawn in ±``radius_jitter`` [m]; with probability ``bow_crossing_prob`` it
is drawn over the whole ±(R2 − R1) instead, which yields the paper's bow-crossing cases
(|R_a − R_b| > 23.7 m) and a continuous spread of |R_a − R_b| for experiment X9.

Goals: ``goal_distance`` beyond P, ρ times that for the overtaken ship, so the two overtaking
goals lie only (1 − ρ)·30 m ≈ 9–14 m apart on one line (the paper's geometry); with
``overtaking_goal_gap`` [m] the overtaking ship's goal lies that far beyond the overtaken one's
(at least ``goal_distance`` beyond P).

Every random number comes from the ``torch.Generator`` passed in, drawn in one call as a block
of uniforms that pure tensor code maps to episodes (so a compiled reset can run it); no loop
over samples.
Config angles are in degrees (config edge); everything returned is SI (m, s, rad).
"""

from __future__ import annotations

import math

import torch
from tensordict import tensorclass
from torch import Tensor

from marine_rl.config.scenario import EncounterConfig
from marine_rl.config.schema import validate
from marine_rl.errors import ConfigError
from marine_rl.maritime.colregs import Encounter, cpa, heading_vector, wrap_to_pi


@tensorclass
class EncounterSample:
    """One encounter per env; batch dims ``[...]``, ship dim of size 2. SI units.

    position ``[..., 2, 2]`` [m], heading ``[..., 2]`` [rad], goal ``[..., 2, 2]`` [m], speed
    ``[..., 2]`` nominal straight-line speed [m/s], rev_fraction ``[..., 2]`` speed / cruise speed
    (revolution-limit fraction, assuming U ∝ n), meeting_point ``[..., 2]`` P [m] (the origin),
    radius ``[..., 2]`` R_a, R_b = distance of each start from P [m], encounter ``[...]`` long
    (:class:`~marine_rl.envs.colregs.Encounter` code).
    """

    position: Tensor
    heading: Tensor
    goal: Tensor
    speed: Tensor
    rev_fraction: Tensor
    meeting_point: Tensor
    radius: Tensor
    encounter: Tensor


def _speed(cfg: EncounterConfig) -> float:
    """The straight-line speed [m/s] of a validated config (the env gives the cruise speed)."""
    validate(cfg, "scenario.")
    if cfg.speed is None:
        raise ConfigError("scenario.speed=None: give the sampler a speed (the ship's cruise speed)")
    return cfg.speed


#: Uniforms in [0, 1) per two-ship encounter (:func:`encounters_from_uniforms`).
ENCOUNTER_UNIFORMS = 16


def fleet_uniforms(n_ships: int) -> int:
    """Uniforms in [0, 1) per episode of ``n_ships`` ships (:func:`fleet_from_uniforms`)."""
    return ENCOUNTER_UNIFORMS if n_ships == 2 else 2 + 3 * n_ships


def overtaking_goal_beyond(cfg: EncounterConfig, rho: Tensor) -> Tensor:
    """How far beyond P [m] the overtaking ship's goal lies with ``cfg.overtaking_goal_gap``:
    that gap past the overtaken ship's goal (ρ·``goal_distance``), at least ``goal_distance``."""
    return torch.clamp(rho * cfg.goal_distance + cfg.overtaking_goal_gap, min=cfg.goal_distance)


def encounters_from_uniforms(cfg: EncounterConfig, speed: float, u: Tensor) -> dict[str, Tensor]:
    """Two-ship encounters (module docstring) from ``u [ENCOUNTER_UNIFORMS, ...]`` uniforms in
    [0, 1) (draw-leading, so a compiled kernel reads each draw contiguously), at straight-line
    ``speed`` [m/s]: the fields of :class:`EncounterSample` as a dict. Pure tensor code (no
    generator, no validation), so it compiles."""
    draws = iter(u.unbind(0))

    def uni(low: Tensor | float, high: Tensor | float) -> Tensor:
        return low + (high - low) * next(draws)

    # encounter type by inverse CDF over the three weights
    w = (cfg.weight_head_on, cfg.weight_crossing, cfg.weight_overtaking)
    total = sum(w)
    u_type = uni(0.0, 1.0)
    encounter = (
        int(Encounter.HEAD_ON)
        + (u_type >= w[0] / total).long()
        + (u_type >= (w[0] + w[1]) / total).long()
    )
    head_on = encounter == int(Encounter.HEAD_ON)
    overtaking = encounter == int(Encounter.OVERTAKING)

    # relative course of ship 1's track with respect to ship 0's track
    sign = torch.where(uni(0.0, 1.0) < 0.5, -1.0, 1.0)
    jh = math.radians(cfg.head_on_jitter_deg)
    c_head_on = math.pi + uni(-jh, jh)
    c_crossing = sign * uni(
        math.radians(cfg.crossing_course_min_deg), math.radians(cfg.crossing_course_max_deg)
    )
    jo = math.radians(cfg.overtaking_course_jitter_deg)
    c_overtaking = uni(-jo, jo)
    course_rel = torch.where(head_on, c_head_on, torch.where(overtaking, c_overtaking, c_crossing))
    track0 = uni(-math.pi, math.pi)
    track = torch.stack((track0, track0 + course_rel), dim=-1)  # direction of travel to P

    # head-on / crossing: equal speeds, R_b − R_a = delta with both radii in [R1, R2]
    span = cfg.r2 - cfg.r1
    wide = uni(0.0, 1.0) < cfg.bow_crossing_prob
    delta_wide, delta_near = uni(-span, span), uni(-cfg.radius_jitter, cfg.radius_jitter)
    delta = torch.where(wide, delta_wide, delta_near)
    r_a = uni(cfg.r1 + (-delta).clamp(min=0.0), cfg.r2 - delta.clamp(min=0.0))
    radius_equal = torch.stack((r_a, r_a + delta), dim=-1)

    # overtaking: fast ship at R_f, slow ship at ρ·R_f + jitter, both in [R1, R2]
    rho = uni(cfg.overtaken_speed_ratio_min, cfg.overtaken_speed_ratio_max)
    jit = uni(-cfg.radius_jitter, cfg.radius_jitter)
    r_fast = uni(torch.clamp((cfg.r1 - jit) / rho, min=cfg.r1), cfg.r2)
    r_slow = torch.clamp(rho * r_fast + jit, max=cfg.r2)
    ship0_fast = (uni(0.0, 1.0) < 0.5).unsqueeze(-1)
    radius_ot = torch.where(
        ship0_fast, torch.stack((r_fast, r_slow), dim=-1), torch.stack((r_slow, r_fast), dim=-1)
    )
    ones = torch.ones_like(rho)
    ratio_ot = torch.where(
        ship0_fast, torch.stack((ones, rho), dim=-1), torch.stack((rho, ones), dim=-1)
    )

    radius = torch.where(overtaking.unsqueeze(-1), radius_ot, radius_equal)
    ratio = torch.where(overtaking.unsqueeze(-1), ratio_ot, torch.ones_like(ratio_ot))

    eps = math.radians(cfg.heading_jitter_deg)
    heading = wrap_to_pi(track + torch.stack((uni(-eps, eps), uni(-eps, eps)), dim=-1))
    position = -radius.unsqueeze(-1) * heading_vector(track)  # P is the origin
    beyond = cfg.goal_distance * ratio  # goals beyond P; the slow ship's ρ times as far
    if cfg.overtaking_goal_gap is not None:  # the fast ship's goal that far past the slow one's
        fast = overtaking_goal_beyond(cfg, rho.unsqueeze(-1))
        beyond = torch.where(overtaking.unsqueeze(-1) & (ratio == 1.0), fast, beyond)
    goal = position + (radius + beyond).unsqueeze(-1) * heading_vector(heading)
    return {
        "position": position,
        "heading": heading,
        "goal": goal,
        "speed": speed * ratio,
        "rev_fraction": ratio,
        "meeting_point": torch.zeros_like(position[..., 0, :]),
        "radius": radius,
        "encounter": encounter,
    }


def _ring(
    cfg: EncounterConfig,
    size: Tensor | int,
    n: int,
    speed: float,
    u: Tensor,
    even: Tensor | None = None,
) -> dict[str, Tensor]:
    """``n`` ship slots of a ring of ``size`` ships converging on P (:func:`sample_fleet`)
    from ``u [..., 2 + 3n]`` uniforms (draw-last); slots beyond ``size`` are filled but unused.

    ``cfg.ring_bearings``: ``even`` bearings 2π/size apart (± a third of that), or ``random``:
    gaps of at least ``ring_min_gap_deg`` with the rest of the circle split at random;
    ``even [...]`` (bool): even bearings there whatever ``cfg.ring_bearings``."""
    index = torch.arange(n, device=u.device, dtype=u.dtype)
    phi0, base_u = u[..., 0:1], u[..., 1:2]
    jitter_phi, jitter_r, jitter_psi = (
        u[..., 2 : 2 + n],
        u[..., 2 + n : 2 + 2 * n],
        u[..., 2 + 2 * n :],
    )
    start = -math.pi + 2 * math.pi * phi0
    spacing = 2 * math.pi / (size if isinstance(size, int) else size.to(u.dtype).unsqueeze(-1))
    phi_even = start + spacing * index + (2 * jitter_phi - 1) * (spacing / 3)
    if cfg.ring_bearings == "even":
        phi = phi_even
    else:
        used = index < (size if isinstance(size, int) else size.unsqueeze(-1))
        weight = torch.where(used, jitter_phi + 1e-3, 0.0)
        gap_min = math.radians(cfg.ring_min_gap_deg)
        free = 2 * math.pi - gap_min * 2 * math.pi / spacing  # the circle less size minimum gaps
        gaps = gap_min + free * weight / weight.sum(-1, keepdim=True)
        phi = start + torch.cumsum(gaps, dim=-1) - gaps
        if even is not None:
            phi = torch.where(even.unsqueeze(-1), phi_even, phi)
    low, high = cfg.r1 + cfg.radius_jitter, cfg.r2 - cfg.radius_jitter
    base = low + (high - low) * base_u
    radius = base + (2 * jitter_r - 1) * cfg.radius_jitter
    position = radius.unsqueeze(-1) * heading_vector(phi)
    eps = math.radians(cfg.heading_jitter_deg)
    heading = wrap_to_pi(phi + math.pi + (2 * jitter_psi - 1) * eps)
    goal = position + (radius + cfg.goal_distance).unsqueeze(-1) * heading_vector(heading)
    ones = torch.ones_like(radius)
    return {
        "position": position,
        "heading": heading,
        "goal": goal,
        "speed": speed * ones,
        "rev_fraction": ones,
        "radius": radius,
    }


def fleet_from_uniforms(
    cfg: EncounterConfig, n_ships: int, speed: float, u: Tensor, even: Tensor | None = None
) -> dict[str, Tensor]:
    """:func:`sample_fleet`'s episodes from ``u [fleet_uniforms(n_ships), ...]`` uniforms in
    [0, 1): the fields of :class:`EncounterSample` as a dict (pure tensor code); ``even
    [...]``: rings with even bearings there (:func:`_ring`)."""
    if n_ships == 2:
        return encounters_from_uniforms(cfg, speed, u)
    out = _ring(cfg, n_ships, n_ships, speed, u.movedim(0, -1), even)
    out["meeting_point"] = torch.zeros_like(out["position"][..., 0, :])
    out["encounter"] = torch.zeros_like(out["radius"][..., 0], dtype=torch.long)
    return out


def scale_about_meeting_point(sample: dict[str, Tensor], u: Tensor, scale_max: float) -> dict:
    """``sample`` (episodes with P at the origin) with positions, goals and radii × s, where
    s = 1 + (``scale_max`` − 1)·``u`` per episode (``u [...]`` uniforms in [0, 1)): every
    distance of the geometry grows by s, headings, speeds and encounter types are kept."""
    s = 1.0 + (scale_max - 1.0) * u
    out = dict(sample)
    out["position"] = sample["position"] * s[..., None, None]
    out["goal"] = sample["goal"] * s[..., None, None]
    out["radius"] = sample["radius"] * s[..., None]
    return out


#: Where absent ships of a mixed-size episode sail [m]: far beyond any sensing range.
ABSENT_DISTANCE = 1e5


def mixed_fleet_uniforms(n_max: int) -> int:
    """Uniforms per episode of :func:`mixed_fleet_from_uniforms` (up to ``n_max`` ships)."""
    return 1 + ENCOUNTER_UNIFORMS + 2 + 3 * n_max


def mixed_fleet_from_uniforms(
    cfg: EncounterConfig,
    n_max: int,
    sizes: tuple[int, ...],
    speed: float,
    u: Tensor,
    even: Tensor | None = None,
) -> dict[str, Tensor]:
    """Episodes of N ships drawn uniformly from ``sizes`` in a fleet of width ``n_max``, from
    ``u [mixed_fleet_uniforms(n_max), ...]`` uniforms: N = 2 as :func:`encounters_from_uniforms`,
    N > 2 as :func:`sample_fleet`'s ring (``cfg.ring_bearings``; even where ``even [...]``);
    ships N … n_max − 1 are absent, sailing straight ``ABSENT_DISTANCE`` away and 1 km apart.
    The fields of :class:`EncounterSample` and ``present [..., n_max]`` (bool)."""
    choice = torch.tensor(sizes, device=u.device)
    size = choice[(u[0] * len(sizes)).long().clamp(max=len(sizes) - 1)]  # [...]
    pair = encounters_from_uniforms(cfg, speed, u[1 : 1 + ENCOUNTER_UNIFORMS])
    ring = _ring(cfg, size, n_max, speed, u[1 + ENCOUNTER_UNIFORMS :].movedim(0, -1), even)
    index = torch.arange(n_max, device=u.device, dtype=u.dtype)
    present = index < size.unsqueeze(-1)
    two = (size == 2).unsqueeze(-1)
    far = torch.stack((ABSENT_DISTANCE + 1e3 * index, torch.full_like(index, ABSENT_DISTANCE)), -1)
    out = {}
    for key, value in ring.items():  # N = 2: ships 0 and 1 from the two-ship sampler
        ship_dim = -1 if value.dim() == two.dim() else -2
        rest = value.narrow(ship_dim, 2, n_max - 2)
        mask = two if ship_dim == -1 else two.unsqueeze(-1)
        out[key] = torch.where(mask, torch.cat((pair[key], rest), dim=ship_dim), value)
    absent = ~present
    out["position"] = torch.where(
        absent.unsqueeze(-1), far.expand_as(out["position"]), out["position"]
    )
    out["heading"] = torch.where(absent, 0.0, out["heading"])
    out["goal"] = torch.where(absent.unsqueeze(-1), far + 1e3, out["goal"])
    out["speed"] = torch.where(absent, speed, out["speed"])
    out["rev_fraction"] = torch.where(absent, 1.0, out["rev_fraction"])
    out["meeting_point"] = torch.zeros_like(out["position"][..., 0, :])
    out["encounter"] = torch.where(size == 2, pair["encounter"], 0)
    out["present"] = present
    return out


def _draw(
    cfg: EncounterConfig,
    n_ships: int,
    batch_shape: tuple[int, ...] | torch.Size | int,
    generator: torch.Generator | None,
    device: torch.device | str | None,
    dtype: torch.dtype,
) -> EncounterSample:
    speed = _speed(cfg)
    shape = (batch_shape,) if isinstance(batch_shape, int) else tuple(batch_shape)
    u = torch.rand(
        (fleet_uniforms(n_ships), *shape), generator=generator, device=device, dtype=dtype
    )
    return EncounterSample(**fleet_from_uniforms(cfg, n_ships, speed, u), batch_size=list(shape))


def sample_encounters(
    cfg: EncounterConfig,
    batch_shape: tuple[int, ...] | torch.Size | int,
    generator: torch.Generator | None = None,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float32,
) -> EncounterSample:
    """Draw ``batch_shape`` two-ship encounters (module docstring). ``generator`` must live on
    ``device``; the same generator state gives the same samples.
    """
    return _draw(cfg, 2, batch_shape, generator, device, dtype)


def straight_line_min_distance(
    sample: EncounterSample, duration_s: float, dt: float | None = None
) -> Tensor:
    """Closest approach [m] of the two ships sailing straight at their nominal speeds for
    ``duration_s`` [s], shape ``[...]``. ``dt`` [s]: evaluate only at multiples of ``dt`` (as an
    env sees it at its steps); None: exact continuous minimum over [0, duration_s].
    """
    vel = sample.speed.unsqueeze(-1) * heading_vector(sample.heading)
    pos = sample.position
    if dt is None:
        _, tcpa = cpa(pos[..., 0, :], vel[..., 0, :], pos[..., 1, :], vel[..., 1, :])
        t = tcpa.clamp(max=duration_s).unsqueeze(-1)
        rel = (pos[..., 1, :] - pos[..., 0, :]) + (vel[..., 1, :] - vel[..., 0, :]) * t
        return torch.linalg.vector_norm(rel, dim=-1)
    n_steps = math.floor(duration_s / dt + 1e-9) + 1
    t = torch.arange(n_steps, device=pos.device, dtype=pos.dtype) * dt  # [T]
    rel0 = (pos[..., 1, :] - pos[..., 0, :]).unsqueeze(-2)  # [..., 1, 2]
    vrel = (vel[..., 1, :] - vel[..., 0, :]).unsqueeze(-2)
    rel = rel0 + vrel * t.unsqueeze(-1)  # [..., T, 2]
    return torch.linalg.vector_norm(rel, dim=-1).amin(dim=-1)


def sample_fleet(
    cfg: EncounterConfig,
    n_ships: int,
    batch_shape: tuple[int, ...] | torch.Size | int,
    generator: torch.Generator | None = None,
    device: torch.device | str | None = None,
    dtype: torch.dtype = torch.float32,
) -> EncounterSample:
    """``n_ships`` ≥ 2 ships converging on P; for two ships exactly :func:`sample_encounters`.

    For more ships each ship starts at a bearing φ_i = φ₀ + 2πi/N (± a third of
    the spacing) from P, at a distance drawn around a common radius (± ``radius_jitter``) in
    [R1, R2], heading for P; goals lie ``goal_distance`` beyond P. Encounter types then follow
    from the geometry (the env classifies every pair); ``encounter`` is NONE here.
    """
    return _draw(cfg, n_ships, batch_shape, generator, device, dtype)
