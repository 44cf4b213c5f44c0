"""AIS/radar-like sensing: each ship observes the K nearest other ships within a range.

Pure tensor code (compiles inside the env's step). Per sensed slot, in the observer's body frame
(x forward, y to starboard): relative position / ``scale``, sin and cos of the relative course
ψ_j − ψ_i, speed over ground / ``speed_scale``, and a presence flag (1 sensed, 0 empty slot; an
empty slot is all zeros). Slots are ordered nearest first.

With ``Sensing.cpa`` (``scenario.sensing=arpa``: what a radar's ARPA plots) four values come
before the presence flag: the relative velocity v_j − v_i in the body frame / ``speed_scale``,
the distance at the closest point of approach DCPA / ``scale`` and the time to it
min(TCPA, ``tcpa_horizon``) / ``tcpa_horizon`` (:func:`~marine_rl.maritime.colregs.cpa`; a pair
already opening has TCPA 0 and DCPA its distance now), computed from the sensed (noisy) values.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

from marine_rl.maritime.colregs import RISK_TCPA, cpa

#: Values per sensed ship (AIS).
SENSED_FEATURES = 6
#: Values ARPA adds per sensed ship: relative velocity (2), DCPA, TCPA.
CPA_FEATURES = 4


class Sensing(NamedTuple):
    """What the sensor sees: ``k`` slots, ``range`` [m]; noise standard deviations
    ``position_noise`` [m] and ``course_noise`` [rad]; ``dropout``: probability that a ship in
    range is missed at a step; ``cpa``: add ARPA's values (module docstring), TCPA capped at
    ``tcpa_horizon`` [s]."""

    k: int
    range: float
    position_noise: float = 0.0
    course_noise: float = 0.0
    dropout: float = 0.0
    cpa: bool = False
    tcpa_horizon: float = RISK_TCPA

    @property
    def features(self) -> int:
        """Values per sensed slot."""
        return SENSED_FEATURES + (CPA_FEATURES if self.cpa else 0)

    @property
    def noisy(self) -> bool:
        """Whether an observation needs random draws (:func:`sensing_draws`)."""
        return self.position_noise > 0.0 or self.course_noise > 0.0 or self.dropout > 0.0


def sensing_draws(
    shape: tuple[int, int, int], generator: torch.Generator, device, dtype
) -> torch.Tensor:
    """The draws of one noisy observation of ``shape [B, n, n]`` pairs: ``[4, B, n, n]``
    (three standard normals, then a uniform in [0, 1))."""
    normal = torch.randn((3, *shape), generator=generator, device=device, dtype=dtype)
    uniform = torch.rand((1, *shape), generator=generator, device=device, dtype=dtype)
    return torch.cat((normal, uniform))


def sense(
    s: Sensing,
    position: torch.Tensor,
    heading: torch.Tensor,
    velocity: torch.Tensor,
    scale: float,
    speed_scale: float,
    draws: torch.Tensor | None = None,
) -> torch.Tensor:
    """The sensed ships ``[B, n, k · s.features]`` (module docstring) of ships at
    ``position [B, n, 2]`` [m] with ``heading [B, n]`` [rad] and ``velocity [B, n, 2]`` [m/s];
    ``draws``: :func:`sensing_draws` where the sensor is noisy."""
    n = position.shape[-2]
    rel = position.unsqueeze(-3) - position.unsqueeze(-2)  # [B, i, j, 2] = p_j - p_i
    course = heading.unsqueeze(-2) - heading.unsqueeze(-1)  # ψ_j - ψ_i
    speed = torch.linalg.vector_norm(velocity, dim=-1).unsqueeze(-2).expand_as(course)
    eye = torch.eye(n, dtype=torch.bool, device=position.device)
    dist = torch.linalg.vector_norm(rel, dim=-1)
    seen = (dist <= s.range) & ~eye
    turn = None
    if draws is not None:
        rel = rel + s.position_noise * draws[:2].movedim(0, -1)
        turn = s.course_noise * draws[2]
        course = course + turn
        seen = seen & (draws[3] >= s.dropout)
    slots = min(s.k, n - 1)
    nearest, index = torch.where(seen, dist, math.inf).topk(slots, dim=-1, largest=False)
    present = torch.isfinite(nearest)

    def pick(x: torch.Tensor) -> torch.Tensor:
        return x.gather(-1, index)

    c, sn = torch.cos(heading).unsqueeze(-1), torch.sin(heading).unsqueeze(-1)
    rx, ry = pick(rel[..., 0]), pick(rel[..., 1])
    dpsi = pick(course)
    forward, starboard = _body(rx, ry, c, sn)
    values = [
        forward / scale,
        starboard / scale,
        torch.sin(dpsi),
        torch.cos(dpsi),
        pick(speed) / speed_scale,
    ]
    if s.cpa:
        v_j = velocity.unsqueeze(-3).expand(*course.shape, 2)  # [B, i, j, 2] = v_j
        v_j = torch.stack((pick(v_j[..., 0]), pick(v_j[..., 1])), dim=-1)
        turn = None if turn is None else pick(turn)
        rel_picked = torch.stack((rx, ry), dim=-1)
        values += _cpa_values(s, rel_picked, turn, v_j, velocity, (c, sn), scale, speed_scale)
    features = torch.stack((*values, torch.ones_like(dpsi)), dim=-1)
    features = torch.where(present.unsqueeze(-1), features, 0.0)  # [B, n, slots, F]
    if slots < s.k:
        pad = features.new_zeros(*features.shape[:-2], s.k - slots, s.features)
        features = torch.cat((features, pad), dim=-2)
    return features.flatten(-2)


def _body(x: torch.Tensor, y: torch.Tensor, c: torch.Tensor, sn: torch.Tensor):
    """Earth-frame components turned into the body frame of a ship with cos ψ = ``c``,
    sin ψ = ``sn``: (forward, starboard)."""
    return x * c + y * sn, y * c - x * sn


def _cpa_values(s: Sensing, rel, turn, v_j, velocity, heading_cs, scale, speed_scale) -> list:
    """ARPA's values ``[B, n, slots]`` each (module docstring) of the picked slots: ``rel``
    ``[B, n, slots, 2]`` [m] and ``v_j`` [m/s] the sensed ships' relative positions and
    velocities (earth frame), ``turn`` the course noise [rad] on them (or None), ``velocity
    [B, n, 2]`` the observers' and ``heading_cs`` their (cos ψ, sin ψ) ``[B, n, 1]``."""
    if turn is not None:  # the sensed course is off by the noise, and so is the velocity
        cn, sn = torch.cos(turn), torch.sin(turn)
        v_j = torch.stack(
            (v_j[..., 0] * cn - v_j[..., 1] * sn, v_j[..., 0] * sn + v_j[..., 1] * cn), dim=-1
        )
    vr = v_j - velocity.unsqueeze(-2)
    origin = rel.new_zeros(2)
    dcpa, tcpa = cpa(origin, origin, rel, vr)
    forward, starboard = _body(vr[..., 0], vr[..., 1], *heading_cs)
    return [
        forward / speed_scale,
        starboard / speed_scale,
        dcpa / scale,
        tcpa.clamp(max=s.tcpa_horizon) / s.tcpa_horizon,
    ]
