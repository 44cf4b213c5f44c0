"""AIS/radar-like sensing: each ship observes the K nearest other ships within a range.

Pure tensor code (compiles inside the env's step). Per sensed slot, in the observer's body frame
(x forward, y to starboard): relative position / ``scale``, sin and cos of the relative course
ψ_j − ψ_i, speed over ground / ``speed_scale``, and a presence flag (1 sensed, 0 empty slot; an
empty slot is all zeros). Slots are ordered nearest first.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch

#: Values per sensed ship.
SENSED_FEATURES = 6


class Sensing(NamedTuple):
    """What the sensor sees: ``k`` slots, ``range`` [m]; noise standard deviations
    ``position_noise`` [m] and ``course_noise`` [rad]; ``dropout``: probability that a ship in
    range is missed at a step."""

    k: int
    range: float
    position_noise: float = 0.0
    course_noise: float = 0.0
    dropout: float = 0.0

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
    """The sensed ships ``[B, n, k · SENSED_FEATURES]`` (module docstring) of ships at
    ``position [B, n, 2]`` [m] with ``heading [B, n]`` [rad] and ``velocity [B, n, 2]`` [m/s];
    ``draws``: :func:`sensing_draws` where the sensor is noisy."""
    n = position.shape[-2]
    rel = position.unsqueeze(-3) - position.unsqueeze(-2)  # [B, i, j, 2] = p_j - p_i
    course = heading.unsqueeze(-2) - heading.unsqueeze(-1)  # ψ_j - ψ_i
    speed = torch.linalg.vector_norm(velocity, dim=-1).unsqueeze(-2).expand_as(course)
    eye = torch.eye(n, dtype=torch.bool, device=position.device)
    dist = torch.linalg.vector_norm(rel, dim=-1)
    seen = (dist <= s.range) & ~eye
    if draws is not None:
        rel = rel + s.position_noise * draws[:2].movedim(0, -1)
        course = course + s.course_noise * draws[2]
        seen = seen & (draws[3] >= s.dropout)
    slots = min(s.k, n - 1)
    nearest, index = torch.where(seen, dist, math.inf).topk(slots, dim=-1, largest=False)
    present = torch.isfinite(nearest)

    def pick(x: torch.Tensor) -> torch.Tensor:
        return x.gather(-1, index)

    c, sn = torch.cos(heading).unsqueeze(-1), torch.sin(heading).unsqueeze(-1)
    rx, ry = pick(rel[..., 0]), pick(rel[..., 1])
    dpsi = pick(course)
    features = torch.stack(
        (
            (rx * c + ry * sn) / scale,
            (ry * c - rx * sn) / scale,
            torch.sin(dpsi),
            torch.cos(dpsi),
            pick(speed) / speed_scale,
            torch.ones_like(dpsi),
        ),
        dim=-1,
    )
    features = torch.where(present.unsqueeze(-1), features, 0.0)  # [B, n, slots, F]
    if slots < s.k:
        pad = features.new_zeros(*features.shape[:-2], s.k - slots, SENSED_FEATURES)
        features = torch.cat((features, pad), dim=-2)
    return features.flatten(-2)
