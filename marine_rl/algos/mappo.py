"""MAPPO and IPPO over several agent groups, from TorchRL's multi-agent PPO losses.

Per group g:

- a stochastic actor on the group's own ``[observation, message_in]``: a ``MultiAgentMLP``
  (parameters shared by the group's agents) → ``NormalParamExtractor`` → ``(g, "loc"),
  (g, "scale")`` → ``ProbabilisticActor`` with a ``TanhNormal`` in the action bounds, which
  writes ``(g, "action")`` and its log-probability ``(g, "action_log_prob")``;
- a value network writing ``(g, "state_value")`` ``[..., n_g, 1]``. MAPPO: V_g of the root
  ``"state"`` (all groups' observations), one value expanded over the group's agents (their
  rewards are the team reward). IPPO: each agent's V of its own observation (+ message_in);
- a ``torchrl.objectives.MAPPOLoss`` / ``IPPOLoss`` (clipped PPO objective, entropy bonus,
  critic loss) with its default estimator, ``MultiAgentGAE``: it broadcasts the root team
  ``done`` / ``terminated`` ``[..., 1]`` over the agent dim of the value, so no done expansion
  is needed.

``update(batch)`` takes one collected ``[num_envs, T]`` batch: advantages and value targets are
computed per group on that layout (time last) under ``no_grad`` with the pre-update critics, then
``epochs`` passes over shuffled minibatches of the flattened batch train all groups' actors and
critics with one Adam optimiser and gradient-norm clipping (actors and critics apart).
Advantages are standardised per minibatch inside the loss (over the batch, per agent).

Defaults (``MAPPOConfig``): lr 5e-3 with the PopArt-normalised critic loss (``value_norm``) and
``init_scale`` 1.0, chosen on navigation over the textbook lr 5e-4 without value normalisation,
which does not learn there (measurements: docs/training.md, MAPPO defaults).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import (
    MultiAgentMLP,
    NormalParamExtractor,
    PopArtValueNorm,
    ProbabilisticActor,
    TanhNormal,
)
from torchrl.objectives import IPPOLoss, MAPPOLoss, ValueEstimators

from marine_rl.algos.networks import _Concat, group_dims, mlp
from marine_rl.config.algo import MAPPOConfig
from marine_rl.errors import ConfigError

LOSS_TERMS = ("loss_objective", "loss_critic", "loss_entropy")


class CentralValue(nn.Module):
    """V(state) ``[..., D] → [..., n_agents, 1]``: one team value shared by the group's agents."""

    def __init__(self, state_dim: int, hidden: Sequence[int], n_agents: int):
        super().__init__()
        self.net = mlp(state_dim, 1, hidden)
        self.n_agents = n_agents

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        v = self.net(state).unsqueeze(-2)
        return v.expand(*v.shape[:-2], self.n_agents, 1)


def _inputs(group: str, dims: dict[str, int]) -> list:
    return [(group, "observation")] + ([(group, "message_in")] if dims["message"] else [])


def make_stochastic_actor(
    group: str,
    dims: dict[str, int],
    action_spec,
    hidden: Sequence[int],
    *,
    share_params: bool = True,
    init_scale: float = 1.0,
    device="cpu",
) -> ProbabilisticActor:
    """TanhNormal actor ``(group, observation|message_in) → (group, action)`` + log-prob.

    ``action_spec``: the group's *unbatched* action spec (bounds of the squashing).
    """
    net = MultiAgentMLP(
        dims["obs"] + dims["message"],
        2 * dims["action"],
        dims["n"],
        centralized=False,
        share_params=share_params,
        num_cells=list(hidden),
        activation_class=nn.Tanh,
        device=device,
    )
    params = TensorDictSequential(
        TensorDictModule(
            _Concat(), in_keys=_inputs(group, dims), out_keys=[(group, "actor_input")]
        ),
        TensorDictModule(
            nn.Sequential(net, NormalParamExtractor(f"biased_softplus_{init_scale:g}")),
            in_keys=[(group, "actor_input")],
            out_keys=[(group, "loc"), (group, "scale")],
        ),
    )
    return ProbabilisticActor(
        params,
        spec=action_spec,
        in_keys=[(group, "loc"), (group, "scale")],
        out_keys=[(group, "action")],
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": action_spec.space.low.to(device),
            "high": action_spec.space.high.to(device),
        },
        return_log_prob=True,
    )


def make_value(
    group: str,
    groups: dict[str, dict[str, int]],
    state_dim: int,
    hidden: Sequence[int],
    *,
    centralised: bool,
    share_params: bool = True,
    device="cpu",
) -> TensorDictModule | TensorDictSequential:
    """``(group, "state_value")`` ``[..., n, 1]``: from the root ``"state"`` (MAPPO) or per agent
    from its own observation and received message (IPPO)."""
    out = [(group, "state_value")]
    d = groups[group]
    if centralised:
        return TensorDictModule(
            CentralValue(state_dim, hidden, d["n"]).to(device), in_keys=["state"], out_keys=out
        )
    net = MultiAgentMLP(
        d["obs"] + d["message"],
        1,
        d["n"],
        centralized=False,
        share_params=share_params,
        num_cells=list(hidden),
        activation_class=nn.Tanh,
        device=device,
    )
    return TensorDictSequential(
        TensorDictModule(_Concat(), in_keys=_inputs(group, d), out_keys=[(group, "critic_input")]),
        TensorDictModule(net, in_keys=[(group, "critic_input")], out_keys=out),
        selected_out_keys=out,
    )


class MAPPO:
    """MAPPO (critics on the global state) or IPPO (per-agent critics) on a multi-group env.

    ``policy`` and ``explore_policy`` are the same stochastic actors: the collector samples them
    (``ExplorationType.RANDOM``), evaluation takes tanh(loc) under ``DETERMINISTIC``.
    """

    trainable = True
    buffer = None  # on-policy: each batch is used once

    def __init__(self, cfg: MAPPOConfig, env, total_frames: int, device: str = "cpu"):
        self.cfg = cfg
        self.device = device
        self.groups = group_dims(env)
        centralised = cfg.name == "mappo"
        if centralised and "state" not in env.observation_spec.keys():
            raise ConfigError("algo.name=mappo: the scenario has no global 'state' for the critics")
        state_dim = env.observation_spec["state"].shape[-1] if centralised else 0
        loss_cls = MAPPOLoss if centralised else IPPOLoss
        actors, losses = {}, {}
        for g, d in self.groups.items():
            actors[g] = make_stochastic_actor(
                g,
                d,
                env.full_action_spec_unbatched[g, "action"],
                cfg.actor_hidden,
                share_params=cfg.share_params,
                init_scale=cfg.init_scale,
                device=device,
            )
            critic = make_value(
                g,
                self.groups,
                state_dim,
                cfg.critic_hidden,
                centralised=centralised,
                share_params=cfg.share_params,
                device=device,
            )
            loss = loss_cls(
                actors[g],
                critic,
                clip_epsilon=cfg.clip_epsilon,
                entropy_coeff=cfg.entropy_coeff,
                critic_coeff=cfg.critic_coeff,
                loss_critic_type=cfg.loss_critic_type,
                normalize_advantage=cfg.normalize_advantage,
                value_norm=PopArtValueNorm(shape=1, device=device) if cfg.value_norm else None,
            )
            # the root done/terminated are the team's: MultiAgentGAE broadcasts them over agents
            loss.set_keys(
                reward=(g, "reward"),
                action=(g, "action"),
                sample_log_prob=actors[g].log_prob_keys[0],  # (g, "action_log_prob")
                value=(g, "state_value"),
                advantage=(g, "advantage"),
                value_target=(g, "value_target"),
                done="done",
                terminated="terminated",
            )
            loss.make_value_estimator(ValueEstimators.MAGAE, gamma=cfg.gamma, lmbda=cfg.lmbda)
            losses[g] = loss
        self.loss = nn.ModuleDict(losses)
        self.policy = TensorDictSequential(*actors.values())
        self.explore_policy = self.policy
        # actors and critics are clipped apart: the critics' larger gradients must not shrink
        # the actors' steps
        self.actor_params = [
            p for loss in losses.values() for p in loss.actor_network_params.values(True, True)
        ]
        self.critic_params = [
            p for loss in losses.values() for p in loss.critic_network_params.values(True, True)
        ]
        self.optim = torch.optim.Adam(self.actor_params + self.critic_params, lr=cfg.lr)
        self.keys = self._train_keys(centralised)
        self.frames = 0

    def _train_keys(self, centralised: bool) -> list:
        """What the minibatch losses read: actor/critic inputs, actions, their log-probs,
        advantages and value targets."""
        keys: list = ["state"] if centralised else []
        for g, loss in self.loss.items():
            tk = loss.tensor_keys
            keys += _inputs(g, self.groups[g])
            keys += [tk.action, tk.sample_log_prob, tk.advantage, tk.value_target]
        return keys

    @torch.no_grad()
    def advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """Write ``(g, "advantage")``, ``(g, "value_target")`` and ``(g, "state_value")``
        ``[E, T, n_g, 1]`` for every group into ``batch`` (``[E, T]``, time last)."""
        for loss in self.loss.values():
            loss.value_estimator(
                batch,
                params=loss.critic_network_params,
                target_params=loss.target_critic_network_params,
            )
        return batch

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """GAE on ``batch`` (``[num_envs, T]``), then ``epochs`` × shuffled minibatches."""
        self.frames += batch.numel()
        if batch.device != torch.device(self.device):
            batch = batch.to(self.device)
        self.advantages(batch)
        flat = batch.select(*self.keys).reshape(-1)
        n = flat.shape[0]
        chunks = max(1, n // self.cfg.minibatch_size)  # near-equal minibatches, none tiny
        sums: dict[str, float] = {}
        steps = 0
        for _ in range(self.cfg.epochs):
            for idx in torch.randperm(n, device=flat.device).tensor_split(chunks):
                mb = flat[idx]
                total = 0.0
                logs = {}
                for g, loss in self.loss.items():
                    out = loss(mb)
                    total = total + sum(out[k] for k in LOSS_TERMS)
                    for k in (*LOSS_TERMS, "entropy", "kl_approx", "clip_fraction"):
                        logs[f"{k}_{g}"] = out[k].detach()
                self.optim.zero_grad(set_to_none=True)
                total.backward()
                torch.nn.utils.clip_grad_norm_(self.actor_params, self.cfg.max_grad_norm)
                torch.nn.utils.clip_grad_norm_(self.critic_params, self.cfg.max_grad_norm)
                self.optim.step()
                for k, v in logs.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                steps += 1
        return {k: v / steps for k, v in sums.items()}

    def state_dict(self) -> dict:
        """Everything needed to resume (weights, value norms, optimiser, counters)."""
        return {
            "loss": self.loss.state_dict(),
            "optim": self.optim.state_dict(),
            "frames": self.frames,
        }

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optim.load_state_dict(state["optim"])
        self.frames = state["frames"]
