"""Actors and critics for ship groups (MADDPG, IDDPG), as TensorDict modules.

- :func:`make_actor`: per-group deterministic actor on the group's own ``observation`` and
  ``message_in``, output in [-1, 1]; with ``binary_message_dims`` the last dims are bits drawn by
  a straight-through 2-way Gumbel-softmax (:class:`GumbelMessageHead`); with ``head="gumbel"``
  the whole action is a relaxed one-hot over its dims (:class:`GumbelSoftmaxHead`, the
  discrete actions of Lowe et al.).
- :class:`JointCritic`: Q(all groups' observations, received messages and actions) — the
  centralised MADDPG critic across heterogeneous groups, which TorchRL does not provide.
- :func:`make_critic`: that critic (``centralised=True``) or an independent per-agent
  Q(own observation, own action) for IDDPG.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import MultiAgentMLP


def group_dims(env) -> dict[str, dict[str, int]]:
    """Per group: agents, observation, received-message and action sizes, read from the specs."""
    obs_spec, act_spec = env.observation_spec, env.full_action_spec
    keys = obs_spec.keys(True, True)
    dims = {}
    for g in act_spec.keys():
        action = act_spec[g, "action"]
        dims[g] = {
            "n": action.shape[-2],
            "obs": obs_spec[g, "observation"].shape[-1],
            "message": obs_spec[g, "message_in"].shape[-1] if (g, "message_in") in keys else 0,
            "action": action.shape[-1],
        }
    return dims


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int]) -> nn.Sequential:
    """ReLU MLP ``in_dim → hidden… → out_dim`` (linear output)."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), nn.ReLU()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class _Concat(nn.Module):
    def forward(self, *tensors: torch.Tensor) -> torch.Tensor:
        return torch.cat(tensors, dim=-1)


def gumbel_softmax(logits: torch.Tensor, tau: float) -> torch.Tensor:
    """Relaxed one-hot sample ``softmax((logits + g) / tau)``, g = −log(−log u), u ~ U(0, 1),
    over the last dim (openai/maddpg's ``SoftCategoricalPd.sample`` at ``tau`` = 1)."""
    gumbel = -torch.log(-torch.log(torch.rand_like(logits).clamp(1e-10, 1.0)))
    return torch.softmax((logits + gumbel) / tau, dim=-1)


def _deterministic() -> bool:
    return exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE)


class GumbelMessageHead(nn.Module):
    """Map ``[..., d + 2b]`` pre-activations to ``[..., d + b]`` actions in [-1, 1].

    The first d values go through tanh; each of the b message bits has two logits and is a 2-way
    Gumbel-softmax with temperature ``tau`` (as in the paper). A bit is always hard, ±1 (the env
    reads > 0 as 1), in the env and in the critic; with gradients (the actor update) it is
    straight-through: hard forward, the relaxed value 2·p(1) − 1 backward (``straight_through``;
    False passes the relaxed value itself). Without gradients (collection, targets) the bit is
    the Gumbel sample (``sample``) or, with ``sample=False``, the argmax (exploration then comes
    from the action noise alone). Under ``ExplorationType.DETERMINISTIC`` it is the argmax.
    """

    def __init__(
        self,
        physical_dims: int,
        message_bits: int,
        tau: float = 1.0,
        *,
        sample: bool = True,
        straight_through: bool = True,
    ):
        super().__init__()
        self.d, self.b, self.tau = physical_dims, message_bits, tau
        self.sample, self.straight_through = sample, straight_through

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        physical = torch.tanh(x[..., : self.d])
        logits = x[..., self.d :].unflatten(-1, (self.b, 2))
        if _deterministic() or not (torch.is_grad_enabled() or self.sample):
            p1 = (logits[..., 1] > logits[..., 0]).to(x.dtype)
        else:
            soft = gumbel_softmax(logits, self.tau)[..., 1]
            hard = (soft > 0.5).to(x.dtype)
            if not torch.is_grad_enabled():
                p1 = hard
            elif self.straight_through:
                p1 = hard + soft - soft.detach()
            else:
                p1 = soft
        return torch.cat((physical, 2.0 * p1 - 1.0), dim=-1)


class GumbelSoftmaxHead(nn.Module):
    """Map ``[..., K]`` logits to a one-hot p over the K action dims, emitted as ``2p − 1`` in
    [-1, 1] (the house action range; the env's ``[-1, 1] → [0, 1]`` rescaling hands mpe2 / VMAS
    p itself, as openai/maddpg hands its env the soft sample).

    Exploring (collection, the actor update, MADDPG's targets: ``ExplorationType.RANDOM``), p
    is a fresh Gumbel-softmax sample at temperature ``tau``, differentiable in the logits. With
    ``hard=False`` what the env, the buffer and the critic see is this soft sample (openai/
    maddpg); with ``hard=True`` it is the sample's argmax one-hot, differentiated straight-through
    (hard forward, the soft sample's gradient). Under ``DETERMINISTIC`` p is the mode
    (``deterministic="softmax"``: ``softmax(logits / tau)``, or its argmax one-hot when hard) or
    still a sample (``"sample"``: openai/maddpg, which has no deterministic mode, evaluates this
    way). ``target``: MADDPG's target actor acts at s′ with a fresh sample (``"sample"``,
    openai/maddpg's ``target_act``) or with the mode (``"mode"``).
    """

    def __init__(
        self,
        tau: float = 1.0,
        deterministic: str = "softmax",
        hard: bool = False,
        target: str = "sample",
    ):
        super().__init__()
        self.tau, self.deterministic, self.hard, self.target = tau, deterministic, hard, target

    def forward(self, logits: torch.Tensor) -> torch.Tensor:
        if _deterministic() and self.deterministic == "softmax":
            return 2.0 * self._mode(logits) - 1.0
        return 2.0 * self._sample(logits) - 1.0

    def target_action(self, logits: torch.Tensor) -> torch.Tensor:
        """MADDPG's target action at s′ (``MADDPGLoss``): a sample or the mode (``target``)."""
        return 2.0 * (self._sample(logits) if self.target == "sample" else self._mode(logits)) - 1.0

    def _sample(self, logits: torch.Tensor) -> torch.Tensor:
        p = gumbel_softmax(logits, self.tau)
        if not self.hard:
            return p
        hard = _one_hot(p)
        return hard + p - p.detach() if torch.is_grad_enabled() else hard

    def _mode(self, logits: torch.Tensor) -> torch.Tensor:
        return _one_hot(logits) if self.hard else torch.softmax(logits / self.tau, dim=-1)


def _one_hot(scores: torch.Tensor) -> torch.Tensor:
    """The argmax of ``scores`` over the last dim as a one-hot of their dtype."""
    return torch.zeros_like(scores).scatter_(-1, scores.argmax(-1, keepdim=True), 1.0)


class _Tanh(nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(x)


def action_head(
    group: str,
    action_dim: int,
    head: str = "tanh",
    binary_message_dims: int = 0,
    bit_options: dict | None = None,
    gumbel_options: dict | None = None,
) -> nn.Module:
    """The module from an actor's pre-activations to its action (:func:`make_actor`'s
    ``head``): tanh, tanh with Gumbel bits, or a Gumbel-softmax one-hot."""
    if head == "gumbel":
        if binary_message_dims:
            raise ValueError(f"group {group!r}: a Gumbel-softmax head has no binary message bits")
        return GumbelSoftmaxHead(**(gumbel_options or {}))
    if binary_message_dims:
        return GumbelMessageHead(
            action_dim - binary_message_dims, binary_message_dims, **(bit_options or {})
        )
    return _Tanh()


def make_actor(
    group: str,
    obs_dim: int,
    message_dim: int,
    action_dim: int,
    n_agents: int,
    hidden: Sequence[int],
    *,
    share_params: bool = True,
    binary_message_dims: int = 0,
    bit_options: dict | None = None,
    head: str = "tanh",
    gumbel_options: dict | None = None,
) -> TensorDictSequential:
    """Deterministic actor ``(group, observation|message_in) → (group, action)``.

    Also writes the pre-squash outputs ``(group, "action_logits")`` (what MADDPG's logit penalty
    regularises). ``head``: ``"tanh"`` (with ``binary_message_dims`` bits, if any) or
    ``"gumbel"`` (:class:`GumbelSoftmaxHead` with ``gumbel_options``; no bits).

    ``message_dim`` is the size of ``message_in`` (0: the group hears nothing). The network is
    shared by the agents of the group (``share_params``) or one per agent (vmapped).
    """
    in_keys = [(group, "observation")] + ([(group, "message_in")] if message_dim else [])
    out_dim = action_dim + binary_message_dims  # a bit needs two logits
    net = MultiAgentMLP(
        obs_dim + message_dim,
        out_dim,
        n_agents,
        centralized=False,
        share_params=share_params,
        num_cells=list(hidden),
        activation_class=nn.ReLU,
    )
    output = action_head(group, action_dim, head, binary_message_dims, bit_options, gumbel_options)
    return TensorDictSequential(
        TensorDictModule(_Concat(), in_keys=in_keys, out_keys=[(group, "actor_input")]),
        TensorDictModule(
            net, in_keys=[(group, "actor_input")], out_keys=[(group, "action_logits")]
        ),
        TensorDictModule(output, in_keys=[(group, "action_logits")], out_keys=[(group, "action")]),
        selected_out_keys=[(group, "action_logits"), (group, "action")],
    )


class JointCritic(nn.Module):
    """Q_g over every group's flattened (observation, message_in, action): ``[..., n_g, 1]``.

    Inputs come in the order of ``in_keys`` as ``[..., n_h, d]`` tensors; all agents of group g
    share the team value (their rewards are the team reward), so one head is expanded over them.
    """

    def __init__(self, in_dim: int, hidden: Sequence[int], n_agents: int):
        super().__init__()
        self.net = mlp(in_dim, 1, hidden)
        self.n_agents = n_agents

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        flat = torch.cat([x.flatten(-2) for x in inputs], dim=-1)
        q = self.net(flat).unsqueeze(-2)
        return q.expand(*q.shape[:-2], self.n_agents, 1)


def make_critic(
    group: str,
    groups: dict[str, dict[str, int]],
    hidden: Sequence[int],
    *,
    centralised: bool = True,
) -> TensorDictModule | TensorDictSequential:
    """Q-value module writing ``(group, "state_action_value")``.

    ``groups``: per group ``{"n": agents, "obs": dim, "message": dim, "action": dim}``.
    Centralised (MADDPG): reads every group's inputs. Independent (IDDPG): each agent's own.
    """
    out = [(group, "state_action_value")]
    if centralised:
        keys, dim = [], 0
        for name, g in groups.items():
            keys.append((name, "observation"))
            keys += [(name, "message_in")] if g["message"] else []
            keys.append((name, "action"))
            dim += g["n"] * (g["obs"] + g["message"] + g["action"])
        return TensorDictModule(JointCritic(dim, hidden, groups[group]["n"]), keys, out)
    g = groups[group]
    keys = [(group, "observation")] + ([(group, "message_in")] if g["message"] else [])
    keys.append((group, "action"))
    net = MultiAgentMLP(
        g["obs"] + g["message"] + g["action"],
        1,
        g["n"],
        centralized=False,
        share_params=True,
        num_cells=list(hidden),
        activation_class=nn.ReLU,
    )
    return TensorDictSequential(
        TensorDictModule(_Concat(), in_keys=keys, out_keys=[(group, "critic_input")]),
        TensorDictModule(net, in_keys=[(group, "critic_input")], out_keys=out),
        selected_out_keys=out,
    )
