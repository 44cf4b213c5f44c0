"""MADDPG and IDDPG losses over several agent groups (paper Algorithm 1).

TorchRL's ``DDPGLoss`` is per group: at s′ it recomputes only its own group's action, so a critic
that also reads the other groups' actions (the speaker's message, in navigation) cannot be
bootstrapped. :class:`MADDPGLoss` is the small TorchRL ``LossModule`` that closes that gap:

- target: y_g = r_g + γ (1 − terminated) Q′_g(o′, μ′_1(o′_1), …, μ′_G(o′_G)) — every group's
  *target* actor acts at s′ (a Gumbel-softmax head with a fresh sample, as openai/maddpg, or
  its mode: ``GumbelSoftmaxHead.target_action``); n-step transitions
  (:mod:`marine_rl.algos.nstep`) bring their own discount γ^m in ``("next", "discount")``;
- critic loss: (Q_g(o, a) − y_g)², with all actions from the batch;
- actor loss: −Q_g(o, a_{−g}, μ_g(o_g)): the other groups' actions come from the batch; a
  Gumbel-softmax head differentiates through a fresh relaxed sample.

With independent critics (``make_critic(..., centralised=False)``) the same loss is IDDPG.
Parameters are functional (``convert_to_functional``) with target copies named
``target_actor_<g>_params`` / ``target_critic_<g>_params``, so ``torchrl.objectives.SoftUpdate``
updates them.

The forward reads each tensor of the batch once and runs the networks' linear layers on plain
tensors with those parameters (no per-call module swaps or TensorDict copies); the actors'
output heads are the modules themselves. Centralised critics share one input per state, built
once for every group. Fleet networks (:mod:`marine_rl.algos.fleet`, set encoders rather than
MLPs) run as modules under their functional parameters (``TensorDict.to_module``). Where a
group's networks read ``(g, "present")`` (a mix of fleet sizes), its losses average over the
present agents only.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import LossModule

from marine_rl.algos.fleet import FleetCritic
from marine_rl.algos.networks import JointCritic
from marine_rl.algos.nstep import DISCOUNT_KEY

Layers = list[tuple[torch.Tensor, torch.Tensor]]
AUTOCAST = {"none": None, "bf16": torch.bfloat16}  # MADDPGConfig.autocast → compute dtype


def linear_layers(params: TensorDictBase) -> Layers:
    """(weight, bias) of each linear layer of an MLP's parameters, in order.

    Weights are ``[out, in]``, or ``[n_agents, out, in]`` for a per-agent (unshared) network.
    """
    items = list(params.items(True, True))
    names = [k[-1] if isinstance(k, tuple) else k for k, _ in items]
    if names != ["weight", "bias"] * (len(items) // 2):
        raise ValueError(f"expected the (weight, bias) pairs of linear layers, got {names}")
    tensors = [v for _, v in items]
    return list(zip(tensors[0::2], tensors[1::2], strict=True))


def mlp_forward(x: torch.Tensor, layers: Layers) -> torch.Tensor:
    """ReLU MLP on ``x``: ``[..., in]`` with shared weights, ``[n_agents, B, in]`` unshared.

    Shared weights run on ``x`` flattened to rows (what ``nn.Linear`` does, so the same numbers),
    so each ReLU acts in place on its layer's own output (no autograd view bookkeeping).
    """
    shared = layers[0][0].dim() == 2
    lead = x.shape[:-1]
    if shared:
        x = x.reshape(-1, x.shape[-1])
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        x = torch.addmm(b, x, w.t()) if shared else torch.baddbmm(b.unsqueeze(-2), x, w.mT)
        if i < last:
            x = torch.relu_(x)  # in place: the linear layers keep their inputs, not outputs
    return x.view(*lead, -1) if shared else x


def signalling_information(logits: torch.Tensor) -> torch.Tensor:
    """H(p̄) − mean H(p) [nats] of the words p = softmax(logits) ``[B, n, K]``, p̄ their batch
    mean per agent: the mutual information between what a speaker observes and what it says,
    estimated over the batch (Eccles et al. 2019, positive signalling); mean over agents."""
    log_p = torch.log_softmax(logits, dim=-1)
    p = log_p.exp()
    mean_p = p.mean(0)
    marginal = -(mean_p * mean_p.clamp_min(1e-12).log()).sum(-1)  # [n]
    conditional = -(p * log_p).sum(-1).mean(0)  # [n]
    return (marginal - conditional).mean()


def _mean(x: torch.Tensor, weight: torch.Tensor | None) -> torch.Tensor:
    """The mean of ``x [B, n, d]``, over the agents of ``weight [B, n, 1]`` (1 present, 0 not)
    where given."""
    if weight is None:
        return x.mean()
    return (x * weight).sum() / (weight.sum() * x.shape[-1]).clamp(min=1.0)


class MADDPGLoss(LossModule):
    """Deterministic policy-gradient losses for every group; outputs ``loss_actor_<g>``,
    ``loss_value_<g>`` and diagnostics ``q_<g>``, ``target_<g>`` (and ``signalling_<g>``).

    ``signalling``: per message group with a Gumbel-softmax head, the weight of the
    :func:`signalling_information` bonus in its actor loss.

    ``autocast``: ``None`` (float32) or a dtype (``torch.bfloat16``) the networks' matrix products
    run in; the losses stay float32.
    """

    def __init__(
        self,
        actors: Mapping[str, TensorDictModuleBase],
        critics: Mapping[str, TensorDictModuleBase],
        gamma: float = 0.95,
        action_penalty: float = 0.0,
        logit_penalty: float = 0.0,
        autocast: torch.dtype | None = None,
        signalling: Mapping[str, float] | None = None,
    ):
        super().__init__()
        self.groups = list(actors)
        self.gamma = float(gamma)
        self.action_penalty = float(action_penalty)
        self.logit_penalty = float(logit_penalty)
        self.signalling = {g: float(w) for g, w in (signalling or {}).items() if w}
        self.autocast = autocast
        with warnings.catch_warnings():  # per-group names cannot be class annotations
            warnings.filterwarnings("ignore", message="The name .* wasn't part of the annotations")
            for g in self.groups:
                self.convert_to_functional(actors[g], f"actor_{g}", create_target_params=True)
                self.convert_to_functional(critics[g], f"critic_{g}", create_target_params=True)
        # what the plain-tensor forward needs of the modules: input keys, heads, critic kinds
        self._actor_keys = {g: list(actors[g].in_keys) for g in self.groups}
        self._heads = {g: actors[g].module[-1].module for g in self.groups}
        self._critic_keys = {g: list(critics[g].in_keys) for g in self.groups}
        # JointCritic: agents its one team value is expanded over; None: a per-agent critic
        self._joint = {
            g: critics[g].module.n_agents if isinstance(critics[g].module, JointCritic) else None
            for g in self.groups
        }
        # fleet networks run as modules (``_run``), the others on their linear layers
        self._fleet = {g: isinstance(critics[g].module, FleetCritic) for g in self.groups}
        self._layers: dict[str, Layers] | None = None

    def _module(self, kind: str, group: str) -> TensorDictModuleBase:
        return getattr(self, f"{kind}_{group}")

    def _params(self, kind: str, group: str, target: bool = False) -> TensorDict:
        return getattr(self, f"{'target_' if target else ''}{kind}_{group}_params")

    def _apply(self, fn):
        self._layers = None  # a cast may replace the tensors: gather them again
        return super()._apply(fn)

    def layers(self) -> dict[str, Layers]:
        """Per network (``actor_<g>``, ``target_critic_<g>``, ``critic_<g>_detached``, …) its
        linear layers: the loss's own parameter tensors, gathered once."""
        if self._layers is None:
            layers = {}
            for g in (g for g in self.groups if not self._fleet[g]):
                for kind in ("actor", "critic"):
                    for target in (False, True):
                        name = f"{'target_' if target else ''}{kind}_{g}"
                        layers[name] = linear_layers(self._params(kind, g, target))
                critic = layers[f"critic_{g}"]
                layers[f"critic_{g}_detached"] = [(w.detach(), b.detach()) for w, b in critic]
            self._layers = layers
        return self._layers

    def _run(self, name: str, inputs: list[torch.Tensor]) -> torch.Tensor:
        """A fleet network by name (``actor_<g>``, ``target_critic_<g>``, ``critic_<g>_detached``,
        as :meth:`layers`) on ``inputs``, under its functional parameters."""
        base = name.removesuffix("_detached")
        kind, g = base.removeprefix("target_").split("_", 1)
        params = self._params(kind, g, base.startswith("target_"))
        if base != name:
            params = params.detach()
        module = self._module(kind, g)
        net = module.module[0].module if kind == "actor" else module.module
        with params.to_module(module):
            return net(*inputs)

    def _act(
        self, g: str, values: Mapping, name: str, target: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(pre-squash outputs, action) of group ``g``'s actor ``name`` (as :meth:`layers`)
        ``[B, n_g, ·]``; ``target``: the action of a target actor at s′ (a Gumbel-softmax
        head's ``target_action``, else the head under the loss's exploration type)."""
        if self._fleet[g]:
            logits = self._run(name, [values[k] for k in self._actor_keys[g]]).float()
        else:
            layers = self.layers()[name]
            x = torch.cat([values[k] for k in self._actor_keys[g]], dim=-1)
            unshared = layers[0][0].dim() == 3
            logits = mlp_forward(x.transpose(0, -2) if unshared else x, layers)
            logits = (logits.transpose(0, -2) if unshared else logits).float()
        head = self._heads[g]
        if target and hasattr(head, "target_action"):
            return logits, head.target_action(logits)
        return logits, head(logits)

    def _critic_input(self, g: str, values: Mapping) -> torch.Tensor | list[torch.Tensor]:
        if self._fleet[g]:  # the module takes its inputs one by one
            return [values[k] for k in self._critic_keys[g]]
        if self._joint[g]:  # JointCritic: every group's inputs, flattened over agents
            return torch.cat([values[k].flatten(-2) for k in self._critic_keys[g]], dim=-1)
        return torch.cat([values[k] for k in self._critic_keys[g]], dim=-1)

    def _critic_inputs(self, values: Mapping) -> dict[str, torch.Tensor]:
        """Per group its critic's input; the centralised critics' common one is built once."""
        inputs: dict[str, torch.Tensor] = {}
        joint = None
        for g in self.groups:
            if self._joint[g] and joint is None:
                joint = self._critic_input(g, values)
            inputs[g] = joint if self._joint[g] else self._critic_input(g, values)
        return inputs

    def _q(self, g: str, x: torch.Tensor | list[torch.Tensor], name: str) -> torch.Tensor:
        """Q_g ``[B, n_g, 1]`` of critic ``name`` (as :meth:`layers`) from its input ``x``."""
        if self._fleet[g]:
            return self._run(name, x).float()
        q = mlp_forward(x, self.layers()[name]).float()
        if self._joint[g]:  # one team value, expanded over the group's agents
            q = q.unsqueeze(-2)
            return q.expand(*q.shape[:-2], self._joint[g], 1)
        return q

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        keys = {k for g in self.groups for k in self._actor_keys[g] + self._critic_keys[g]}
        now = {k: tensordict.get(k) for k in keys}
        nxt = {k: tensordict.get(("next", *k)) for k in keys if k[-1] != "action"}
        cast = (
            torch.autocast(now[(self.groups[0], "action")].device.type, dtype=self.autocast)
            if self.autocast is not None
            else contextlib.nullcontext()
        )
        out: dict[str, torch.Tensor] = {}
        with cast:
            with torch.no_grad():
                for h in self.groups:
                    nxt[(h, "action")] = self._act(h, nxt, f"target_actor_{h}", target=True)[1]
                not_term = 1.0 - tensordict.get(("next", "terminated")).to(
                    torch.get_default_dtype()
                )
                # γ (1 − terminated); n-step transitions bring their own γ^m
                discount = tensordict.get(DISCOUNT_KEY, None)
                bootstrap = (self.gamma if discount is None else discount) * not_term
                x_next = self._critic_inputs(nxt)
            x_now = self._critic_inputs(now)
            for g in self.groups:
                present = now.get((g, "present"))  # [B, n] where fleet sizes mix
                weight = None if present is None else present.unsqueeze(-1).float()
                reward = tensordict.get(("next", g, "reward"))
                with torch.no_grad():
                    q_next = self._q(g, x_next[g], f"target_critic_{g}")
                    y = reward + bootstrap.unsqueeze(-1) * q_next
                q = self._q(g, x_now[g], f"critic_{g}")
                out[f"loss_value_{g}"] = _mean((q - y).pow(2), weight)
                out[f"q_{g}"] = q.detach().mean()
                out[f"target_{g}"] = y.mean()

                # TorchRL runs a loss's forward under ExplorationType.DETERMINISTIC; the actor
                # update needs the stochastic (Gumbel-softmax) path, or a binary message head's
                # argmax cuts the gradient to its bits
                with set_exploration_type(ExplorationType.RANDOM):
                    logits, action = self._act(g, now, f"actor_{g}")
                x_pi = self._critic_input(g, {**now, (g, "action"): action})
                q_pi = self._q(g, x_pi, f"critic_{g}_detached")
                loss = -_mean(q_pi, weight)
                if self.action_penalty:
                    loss = loss + self.action_penalty * _mean(action.pow(2), weight)
                if self.logit_penalty:  # pre-squash, as Lowe et al.: keeps tanh out of saturation
                    loss = loss + self.logit_penalty * _mean(logits.pow(2), weight)
                if g in self.signalling:
                    information = signalling_information(logits / self._heads[g].tau)
                    out[f"signalling_{g}"] = information.detach()
                    loss = loss - self.signalling[g] * information
                out[f"loss_actor_{g}"] = loss
        return TensorDict(out, batch_size=[])
