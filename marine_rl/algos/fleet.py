"""Fleet networks: one actor and one centralised critic for any number of ships.

The ships share parameters, and what a ship hears (the other ships' messages) and senses (the
AIS slots, :mod:`marine_rl.maritime.sensing`) enter as sets, encoded as deep sets (Zaheer et al.
2017): every element through a small MLP φ, then the mean and the max over the elements (empty
sensor slots masked out). Outputs therefore depend neither on the other ships' order nor on
their number, and the same weights run a fleet of any size. MADDPG's critic for ship i reads
its own observation, received messages and action, and the set of the other ships'
(observation, action) pairs: the centralised critic over the fleet in the same form. Where the
env mixes fleet sizes (``scenario.fleet_sizes``), ``("ships", "present")`` masks the absent
ships out of every set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn

from marine_rl.algos.networks import mlp


@dataclass(frozen=True)
class FleetLayout:
    """Where a ship's inputs sit: ``own`` observation values first, then ``sensed_slots``
    AIS slots of ``sensed_features`` values each (presence flag last;
    :mod:`marine_rl.maritime.sensing`); ``message`` values per sender in ``message_in``."""

    own: int
    sensed_slots: int
    sensed_features: int
    message: int
    present: bool = False  # the env marks absent ships (("ships", "present"))

    @classmethod
    def of_env(cls, env) -> FleetLayout:
        """The layout of a collision env (:class:`~marine_rl.envs.collision.ShipCollisionEnv`)."""
        sensing = env.sensing
        slots = 0 if sensing is None else sensing.k
        width = 0 if sensing is None else sensing.features
        return cls(
            own=env.ship_obs_dim - slots * width,
            sensed_slots=slots,
            sensed_features=width,
            message=env.message_dim,
            present=env.constants.fleet_sizes is not None,
        )

    def keys(self, group: str) -> list[tuple[str, str]]:
        """The observation keys the fleet networks read, in their arguments' order."""
        keys = [(group, "observation")] + ([(group, "message_in")] if self.message else [])
        return keys + ([(group, "present")] if self.present else [])


def senders(present: torch.Tensor) -> torch.Tensor:
    """Which senders of each ship's ``message_in`` are present ``[..., n, n − 1]`` (senders
    in index order, the ship itself left out) from ``present [..., n]``."""
    n = present.shape[-1]
    eye = torch.eye(n, dtype=torch.bool, device=present.device)
    others = torch.arange(n, device=present.device).expand(n, n)[~eye].view(n, n - 1)
    return present[..., others]


class SetPool(nn.Module):
    """Deep-set encoding ``[..., m, d] → [..., 2e]``: φ per element, then the masked mean and
    max over the m elements (an empty set encodes as zeros)."""

    def __init__(self, in_dim: int, embed: int, hidden: Sequence[int] = ()):
        super().__init__()
        self.phi = nn.Sequential(mlp(in_dim, embed, hidden), nn.ReLU())
        self.out_dim = 2 * embed

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        h = self.phi(x)
        if mask is None:
            return torch.cat((h.mean(-2), h.amax(-2)), dim=-1)
        m = mask.unsqueeze(-1).to(h.dtype)
        count = m.sum(-2)
        mean = (h * m).sum(-2) / count.clamp(min=1.0)
        top = torch.where(mask.unsqueeze(-1), h, -math.inf).amax(-2)
        return torch.cat((mean, torch.where(count > 0, top, 0.0)), dim=-1)


class ShipEncoder(nn.Module):
    """A ship's own view as one vector: its own observation values, the pooled received
    messages and the pooled sensed ships ``[..., n, own + 2e (+ 2e)]``."""

    def __init__(self, layout: FleetLayout, embed: int):
        super().__init__()
        self.layout = layout
        self.messages = SetPool(layout.message, embed) if layout.message else None
        self.sensed = SetPool(layout.sensed_features, embed) if layout.sensed_slots else None
        self.out_dim = layout.own + sum(
            p.out_dim for p in (self.messages, self.sensed) if p is not None
        )

    def forward(
        self,
        observation: torch.Tensor,
        message_in: torch.Tensor | None,
        present: torch.Tensor | None = None,
    ) -> torch.Tensor:
        parts = [observation[..., : self.layout.own]]
        if self.messages is not None:
            heard = message_in.unflatten(-1, (-1, self.layout.message))  # [..., n, n-1, k]
            parts.append(self.messages(heard, None if present is None else senders(present)))
        if self.sensed is not None:
            slots = observation[..., self.layout.own :].unflatten(
                -1, (-1, self.layout.sensed_features)
            )
            parts.append(self.sensed(slots, slots[..., -1] > 0.5))
        return torch.cat(parts, dim=-1)


class FleetActor(nn.Module):
    """Pre-activations ``[..., n, out_dim]`` of every ship from its own view (any n)."""

    def __init__(self, layout: FleetLayout, out_dim: int, hidden: Sequence[int], embed: int = 32):
        super().__init__()
        self.encoder = ShipEncoder(layout, embed)
        self.net = mlp(self.encoder.out_dim, out_dim, hidden)

    def forward(self, observation, message_in=None, present=None) -> torch.Tensor:
        return self.net(self.encoder(observation, message_in, present))


class FleetCritic(nn.Module):
    """Q_i ``[..., n, 1]`` of every ship i from its own view and action and the set of the other
    ships' (observation, action), mean- and max-pooled over j ≠ i (any n ≥ 2)."""

    def __init__(
        self,
        layout: FleetLayout,
        obs_dim: int,
        action_dim: int,
        hidden: Sequence[int],
        embed: int = 64,
    ):
        super().__init__()
        self.encoder = ShipEncoder(layout, embed // 2)
        self.others = SetPool(obs_dim + action_dim, embed)
        self.net = mlp(self.encoder.out_dim + action_dim + self.others.out_dim, 1, hidden)

    def forward(self, observation, message_in, *rest: torch.Tensor) -> torch.Tensor:
        """``rest``: (present, action) with the env's presence mask, else (action,)."""
        present, action = rest if len(rest) == 2 else (None, rest[0])
        n = observation.shape[-2]
        own = torch.cat((self.encoder(observation, message_in, present), action), dim=-1)
        pairs = torch.cat((observation, action), dim=-1)  # [..., n, d]
        # element j of ship i's set, for every i: [..., n, n, d], j = i masked out
        expanded = pairs.unsqueeze(-3).expand(*pairs.shape[:-2], n, n, pairs.shape[-1])
        mask = ~torch.eye(n, dtype=torch.bool, device=pairs.device)
        mask = mask.expand(*pairs.shape[:-2], n, n)
        if present is not None:
            mask = mask & present.unsqueeze(-2)
        pooled = self.others(expanded, mask)
        return self.net(torch.cat((own, pooled), dim=-1))


def make_fleet_actor(
    group: str, layout: FleetLayout, action_dim: int, out_dim: int, hidden, output: nn.Module
) -> TensorDictSequential:
    """The fleet actor as :func:`~marine_rl.algos.networks.make_actor` builds actors: writes
    ``(group, "action_logits")`` and ``(group, "action")`` (``output`` maps one to the other)."""
    keys = layout.keys(group)
    return TensorDictSequential(
        TensorDictModule(
            FleetActor(layout, out_dim, hidden), in_keys=keys, out_keys=[(group, "action_logits")]
        ),
        TensorDictModule(output, in_keys=[(group, "action_logits")], out_keys=[(group, "action")]),
        selected_out_keys=[(group, "action_logits"), (group, "action")],
    )


def make_fleet_critic(
    group: str, layout: FleetLayout, obs_dim: int, action_dim: int, hidden
) -> TensorDictModule:
    """The fleet critic writing ``(group, "state_action_value")``."""
    keys = [*layout.keys(group), (group, "action")]
    return TensorDictModule(
        FleetCritic(layout, obs_dim, action_dim, hidden),
        in_keys=keys,
        out_keys=[(group, "state_action_value")],
    )
