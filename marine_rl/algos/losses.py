"""MADDPG and IDDPG losses over several agent groups (paper Algorithm 1).

TorchRL's ``DDPGLoss`` is per group: at s′ it recomputes only its own group's action, so a critic
that also reads the other groups' actions (the speaker's message, in navigation) cannot be
bootstrapped. :class:`MADDPGLoss` is the small TorchRL ``LossModule`` that closes that gap:

- target: y_g = r_g + γ (1 − terminated) Q′_g(o′, μ′_1(o′_1), …, μ′_G(o′_G)) — every group's
  *target* actor acts at s′;
- critic loss: (Q_g(o, a) − y_g)², with all actions from the batch;
- actor loss: −Q_g(o, a_{−g}, μ_g(o_g)): the other groups' actions come from the batch.

With independent critics (``make_critic(..., centralised=False)``) the same loss is IDDPG.
Parameters are functional (``convert_to_functional``) with target copies named
``target_actor_<g>_params`` / ``target_critic_<g>_params``, so ``torchrl.objectives.SoftUpdate``
updates them.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import LossModule


class MADDPGLoss(LossModule):
    """Deterministic policy-gradient losses for every group; outputs ``loss_actor_<g>``,
    ``loss_value_<g>`` and diagnostics ``q_<g>``, ``target_<g>``."""

    def __init__(
        self,
        actors: Mapping[str, TensorDictModuleBase],
        critics: Mapping[str, TensorDictModuleBase],
        gamma: float = 0.95,
        action_penalty: float = 0.0,
        logit_penalty: float = 0.0,
    ):
        super().__init__()
        self.groups = list(actors)
        self.gamma = float(gamma)
        self.action_penalty = float(action_penalty)
        self.logit_penalty = float(logit_penalty)
        with warnings.catch_warnings():  # per-group names cannot be class annotations
            warnings.filterwarnings("ignore", message="The name .* wasn't part of the annotations")
            for g in self.groups:
                self.convert_to_functional(actors[g], f"actor_{g}", create_target_params=True)
                self.convert_to_functional(critics[g], f"critic_{g}", create_target_params=True)

    def _module(self, kind: str, group: str) -> TensorDictModuleBase:
        return getattr(self, f"{kind}_{group}")

    def _params(self, kind: str, group: str, target: bool = False) -> TensorDict:
        return getattr(self, f"{'target_' if target else ''}{kind}_{group}_params")

    def _act(self, td: TensorDictBase, group: str, target: bool) -> TensorDictBase:
        with self._params("actor", group, target).to_module(self._module("actor", group)):
            return self._module("actor", group)(td)

    def _q(self, td: TensorDictBase, group: str, params: TensorDict) -> torch.Tensor:
        with params.to_module(self._module("critic", group)):
            return self._module("critic", group)(td).get((group, "state_action_value"))

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        out: dict[str, torch.Tensor] = {}
        with torch.no_grad():
            nxt = tensordict.get("next").copy()
            for h in self.groups:
                nxt = self._act(nxt, h, target=True)
            not_term = 1.0 - nxt.get("terminated").to(torch.get_default_dtype())
        for g in self.groups:
            reward = tensordict.get(("next", g, "reward"))
            with torch.no_grad():
                q_next = self._q(nxt, g, self._params("critic", g, target=True))
                y = reward + self.gamma * not_term.unsqueeze(-1) * q_next
            q = self._q(tensordict.copy(), g, self._params("critic", g))
            out[f"loss_value_{g}"] = (q - y).pow(2).mean()
            out[f"q_{g}"] = q.detach().mean()
            out[f"target_{g}"] = y.mean()

            # TorchRL runs a loss's forward under ExplorationType.DETERMINISTIC; the actor update
            # needs the stochastic (Gumbel-softmax) path, or a binary message head's argmax cuts
            # the gradient to its bits
            with set_exploration_type(ExplorationType.RANDOM):
                acted = self._act(tensordict.copy(), g, target=False)
            q_pi = self._q(acted, g, self._params("critic", g).detach())
            loss = -q_pi.mean()
            if self.action_penalty:
                loss = loss + self.action_penalty * acted.get((g, "action")).pow(2).mean()
            if self.logit_penalty:  # pre-squash, as Lowe et al.: keeps tanh out of saturation
                loss = loss + self.logit_penalty * acted.get((g, "action_logits")).pow(2).mean()
            out[f"loss_actor_{g}"] = loss
        return TensorDict(out, batch_size=[])
