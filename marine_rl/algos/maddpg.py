"""MADDPG and IDDPG losses over several agent groups (SPEC L1, L2; paper Algorithm 1).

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
from dataclasses import asdict, dataclass, replace

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import OrnsteinUhlenbeckProcessModule
from torchrl.objectives import LossModule, SoftUpdate

from marine_rl.algos.networks import make_actor, make_critic
from marine_rl.errors import ConfigError, check_bools, check_range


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
            # the gradient to its bits (SPEC C3)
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


@dataclass
class MADDPGConfig:
    """Hyperparameters of MADDPG / IDDPG (``conf/algo/maddpg.yaml``, ``iddpg.yaml``).

    ``null`` (None) fields take the scenario's default from :data:`SCENARIO_DEFAULTS` (the
    paper's Table 1 where it gives a value).
    """

    name: str = "maddpg"
    actor_hidden: list[int] | None = None
    critic_hidden: list[int] | None = None
    lr_actor: float | None = None
    lr_critic: float | None = None
    batch_size: int | None = None
    gamma: float = 0.95
    tau: float = 0.01
    buffer_size: int = 1_000_000
    updates_per_batch: int | None = None  # gradient steps per collected batch
    warmup_frames: int = 0  # frames collected before the first update
    share_params: bool = True  # one actor (and critic) network per group, shared by its agents
    ou_sigma: float | None = None  # OU noise scale (stationary std σ/√(2θ))
    ou_theta: float = 0.15
    noise_init: float = 1.0  # OU noise scale, annealed linearly ...
    noise_end: float = 0.1
    noise_anneal_frames: int | None = None  # ... over this many frames (None: 60% of the run)
    grad_clip: float = 1.0
    action_penalty: float = 1e-3  # on the actions in [-1, 1]
    logit_penalty: float | None = None  # on the pre-squash outputs (None: scenario default)
    # binary messages (bsc channel, SPEC C3): bits collected as Gumbel samples ("gumbel") or as
    # the argmax with the OU noise flipping them ("ou"); the actor update is straight-through
    # (hard forward, relaxed gradient) or passes the relaxed value ("relaxed")
    bit_exploration: str = "ou"
    bit_gradient: str = "straight_through"
    gumbel_tau: float = 1.0

    def validate(self) -> MADDPGConfig:
        """Raise :class:`ConfigError` naming the first bad field."""
        check_bools("algo.", self)
        if self.name not in ("maddpg", "iddpg"):
            raise ConfigError(f"algo.name={self.name!r}: choose maddpg or iddpg")
        for field_name in ("lr_actor", "lr_critic"):
            value = getattr(self, field_name)
            if value is not None:
                check_range(f"algo.{field_name}", value, 0.0, 1.0, low_inclusive=False)
        if self.batch_size is not None:
            check_range("algo.batch_size", self.batch_size, 1, None)
        if self.updates_per_batch is not None:
            check_range("algo.updates_per_batch", self.updates_per_batch, 1, None)
        check_range("algo.gamma", self.gamma, 0.0, 1.0)
        check_range("algo.tau", self.tau, 0.0, 1.0, low_inclusive=False)
        check_range("algo.buffer_size", self.buffer_size, 1, None)
        check_range("algo.warmup_frames", self.warmup_frames, 0, None)
        if self.ou_sigma is not None:
            check_range("algo.ou_sigma", self.ou_sigma, 0.0, None)
        check_range("algo.ou_theta", self.ou_theta, 0.0, None)
        check_range("algo.noise_init", self.noise_init, 0.0, None)
        check_range("algo.noise_end", self.noise_end, 0.0, None)
        check_range("algo.grad_clip", self.grad_clip, 0.0, None, low_inclusive=False)
        check_range("algo.action_penalty", self.action_penalty, 0.0, None)
        if self.logit_penalty is not None:
            check_range("algo.logit_penalty", self.logit_penalty, 0.0, None)
        if self.bit_exploration not in ("gumbel", "ou"):
            raise ConfigError(f"algo.bit_exploration={self.bit_exploration!r}: gumbel or ou")
        if self.bit_gradient not in ("straight_through", "relaxed"):
            raise ConfigError(
                f"algo.bit_gradient={self.bit_gradient!r}: straight_through or relaxed"
            )
        check_range("algo.gumbel_tau", self.gumbel_tau, 0.0, None, low_inclusive=False)
        for field_name in ("actor_hidden", "critic_hidden"):
            value = getattr(self, field_name)
            if value is not None and (not value or any(int(w) < 1 for w in value)):
                raise ConfigError(f"algo.{field_name}={value!r}: a non-empty list of widths >= 1")
        return self

    def resolved(self, scenario: str) -> MADDPGConfig:
        """A copy with the ``None`` fields filled from the scenario's defaults."""
        defaults = SCENARIO_DEFAULTS.get(scenario, SCENARIO_DEFAULTS["navigation"])
        values = {
            k: (defaults[k] if v is None and k in defaults else v) for k, v in asdict(self).items()
        }
        return replace(self, **values)


#: Paper Table 1 network sizes, learning rates and batch sizes per scenario. Updates per batch,
#: the OU scale and the logit penalty (the paper gives none of them) are ours, measured on
#: navigation (docs/training.md): 64 updates per batch beat 32; σ = 0.5 reached 99.8% evaluation
#: success at 120k frames where σ = 0.3 gave 37% and σ = 0.15 gave 6% (seed 0); without a logit
#: penalty seeds 1 and 2 saturated every action at ±1 (a frozen policy, 47% and 10%), with 1e-3
#: they reached 94.5% and 89% at 150k frames. Collision learns well without it (σ = 0.3).
SCENARIO_DEFAULTS: dict[str, dict] = {
    "navigation": {
        "actor_hidden": [64, 64, 64],
        "critic_hidden": [64, 64],
        "lr_actor": 2e-3,
        "lr_critic": 1e-2,
        "batch_size": 1024,
        "updates_per_batch": 64,
        "ou_sigma": 0.5,
        "logit_penalty": 1e-3,
    },
    "collision": {
        "actor_hidden": [256, 256],
        "critic_hidden": [128, 128],
        "lr_actor": 5e-4,
        "lr_critic": 1e-3,
        "batch_size": 512,
        "updates_per_batch": 64,
        "ou_sigma": 0.3,
        "logit_penalty": 0.0,
    },
}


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


class MADDPG:
    """MADDPG (centralised critics) or IDDPG (independent critics) on a multi-group env.

    ``policy`` acts deterministically; ``explore_policy`` adds Ornstein–Uhlenbeck noise per group;
    ``update(batch)`` stores a collected batch and runs the gradient steps.
    """

    on_policy = False
    trainable = True

    def __init__(self, cfg: MADDPGConfig, env, scenario: str, total_frames: int, device="cpu"):
        self.cfg = cfg = cfg.validate().resolved(scenario)
        self.groups = group_dims(env)
        binary = getattr(env.base_env, "binary_messages", False)
        actors = {}
        for g, d in self.groups.items():
            # the talking part of the action is bits under a binary channel
            bits = 0
            if binary:
                bits = d["action"] if g == "speaker" else max(0, d["action"] - 2)
            actors[g] = make_actor(
                g,
                d["obs"],
                d["message"],
                d["action"],
                d["n"],
                cfg.actor_hidden,
                share_params=cfg.share_params,
                binary_message_dims=bits,
                bit_options={
                    "tau": cfg.gumbel_tau,
                    "sample": cfg.bit_exploration == "gumbel",
                    "straight_through": cfg.bit_gradient == "straight_through",
                },
            ).to(device)
        critics = {
            g: make_critic(g, self.groups, cfg.critic_hidden, centralised=cfg.name == "maddpg").to(
                device
            )
            for g in self.groups
        }
        self.policy = TensorDictSequential(*actors.values())
        anneal = cfg.noise_anneal_frames or max(1, int(0.6 * total_frames))
        self.noise = [
            OrnsteinUhlenbeckProcessModule(
                env.full_action_spec_unbatched[g, "action"].to(device),
                eps_init=cfg.noise_init,
                eps_end=cfg.noise_end,
                annealing_num_steps=anneal,
                n_steps_annealing=anneal,
                theta=cfg.ou_theta,
                sigma=cfg.ou_sigma,
                dt=1.0,
                action_key=(g, "action"),
                device=device,
            )
            for g in self.groups
        ]
        for g, noise in zip(self.groups, self.noise, strict=True):
            # TorchRL keeps every OU process's state under the same root keys
            # ("_ou_prev_noise", "_ou_steps"): without this the groups would share one process
            # (and break where their action sizes differ). Each group keeps its own, at the root
            # (the collector carries root keys from step to step, not ones nested in a group).
            noise.ou._noise_key, noise.ou._steps_key = f"_ou_prev_noise_{g}", f"_ou_steps_{g}"
            noise.ou.out_keys = [noise.ou.noise_key, noise.ou.steps_key]
            noise.out_keys = [noise.ou.key, *noise.ou.out_keys]
        self.explore_policy = TensorDictSequential(
            *[
                TensorDictSequential(actors[g], noise)
                for g, noise in zip(self.groups, self.noise, strict=True)
            ]
        )
        self.loss = MADDPGLoss(
            actors,
            critics,
            gamma=cfg.gamma,
            action_penalty=cfg.action_penalty,
            logit_penalty=cfg.logit_penalty,
        )
        self.target_updater = SoftUpdate(self.loss, tau=cfg.tau)
        self.actor_params = [
            p
            for g in self.groups
            for p in getattr(self.loss, f"actor_{g}_params").values(True, True)
        ]
        self.critic_params = [
            p
            for g in self.groups
            for p in getattr(self.loss, f"critic_{g}_params").values(True, True)
        ]
        self.optim_actor = torch.optim.Adam(self.actor_params, lr=cfg.lr_actor)
        self.optim_critic = torch.optim.Adam(self.critic_params, lr=cfg.lr_critic)
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(cfg.buffer_size, device=device),
            sampler=RandomSampler(),
            batch_size=cfg.batch_size,
        )
        self.keys = self._transition_keys()
        self.frames = 0

    def _transition_keys(self) -> list:
        keys: list = []
        for g, d in self.groups.items():
            obs = [(g, "observation")] + ([(g, "message_in")] if d["message"] else [])
            keys += obs + [(g, "action"), ("next", g, "reward")] + [("next", *k) for k in obs]
        return [*keys, ("next", "terminated")]

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Store ``batch`` and run ``updates_per_batch`` gradient steps; return mean losses."""
        self.buffer.extend(batch.select(*self.keys).reshape(-1))
        self.frames += batch.numel()
        for noise in self.noise:
            noise.step(batch.numel())
        if self.frames < self.cfg.warmup_frames or len(self.buffer) < self.cfg.batch_size:
            return {}
        sums: dict[str, float] = {}
        for _ in range(self.cfg.updates_per_batch):
            out = self.loss(self.buffer.sample())
            value = sum(out[f"loss_value_{g}"] for g in self.groups)
            actor = sum(out[f"loss_actor_{g}"] for g in self.groups)
            self.optim_critic.zero_grad(set_to_none=True)
            self.optim_actor.zero_grad(set_to_none=True)
            (value + actor).backward()
            torch.nn.utils.clip_grad_norm_(self.critic_params, self.cfg.grad_clip)
            torch.nn.utils.clip_grad_norm_(self.actor_params, self.cfg.grad_clip)
            self.optim_critic.step()
            self.optim_actor.step()
            self.target_updater.step()
            for key, v in out.items():
                sums[key] = sums.get(key, 0.0) + float(v.detach())
        return {k: v / self.cfg.updates_per_batch for k, v in sums.items()}

    def state_dict(self) -> dict:
        """Everything needed to resume (weights, targets, optimisers, noise, counters)."""
        return {
            "loss": self.loss.state_dict(),
            "optim_actor": self.optim_actor.state_dict(),
            "optim_critic": self.optim_critic.state_dict(),
            "noise": [n.state_dict() for n in self.noise],
            "frames": self.frames,
        }

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optim_actor.load_state_dict(state["optim_actor"])
        self.optim_critic.load_state_dict(state["optim_critic"])
        for n, s in zip(self.noise, state["noise"], strict=True):
            n.load_state_dict(s)
        self.frames = state["frames"]
