"""Schemas of the algorithms (``conf/algo/<name>.yaml``), without torch.

A field left ``None`` takes the scenario's default (:mod:`marine_rl.config.registry`); the run
config resolves it before anything is built, so ``--cfg job`` shows the value a run uses.
"""

from __future__ import annotations

from dataclasses import dataclass

from marine_rl.config.schema import param
from marine_rl.errors import ConfigError


@dataclass
class AlgoConfig:
    """What every algorithm config has: its registry name."""

    name: str


def _check_widths(cfg: AlgoConfig, prefix: str) -> None:
    """Hidden widths: a non-empty list."""
    for name in ("actor_hidden", "critic_hidden"):
        if getattr(cfg, name) == []:
            raise ConfigError(f"{prefix}{name}=[]: a non-empty list of widths >= 1")


@dataclass
class MADDPGConfig(AlgoConfig):
    """MADDPG (centralised critics) / IDDPG (``name: iddpg``, independent critics)."""

    name: str = param("maddpg", choices=("maddpg", "iddpg"))
    actor_hidden: list[int] | None = param(None, 1)  # hidden widths
    critic_hidden: list[int] | None = param(None, 1)
    lr_actor: float | None = param(None, 0.0, 1.0, low_open=True)
    lr_critic: float | None = param(None, 0.0, 1.0, low_open=True)
    # both learning rates scaled linearly with the run's frames, from 1 at its first frame to
    # this factor at its last (1: constant)
    lr_end: float = param(1.0, 0.0, 1.0)
    batch_size: int | None = param(None, 1)
    gamma: float = param(0.95, 0.0, 1.0)
    tau: float = param(0.01, 0.0, 1.0, low_open=True)  # soft target update rate
    buffer_size: int = param(1_000_000, 1)  # replay buffer capacity [transitions]
    updates_per_batch: int | None = param(None, 1)  # gradient steps per collected batch
    warmup_frames: int = param(0, 0)  # frames collected before the first update
    # n-step TD targets: rewards summed over up to n steps of an episode, bootstrapped with
    # γ^m at the state m ≤ n steps on (marine_rl.algos.nstep); 1: one-step targets
    n_steps: int = param(1, 1)
    share_params: bool = True  # one actor (and critic) per group, shared by its agents
    # fleet networks (marine_rl.algos.fleet, collision, maddpg): shared-weight set encoders of
    # the received messages and sensed ships, so one policy runs any number of ships
    fleet: bool = False
    ou_sigma: float | None = param(None, 0.0)  # OU noise scale (stationary std σ/√(2θ))
    ou_theta: float = param(0.15, 0.0)
    noise_init: float = param(1.0, 0.0)  # OU noise scale, annealed linearly ...
    noise_end: float = param(0.1, 0.0)
    noise_anneal_frames: int | None = param(None, 1)  # ... over this many frames (None: 60%)
    grad_clip: float = param(1.0, 0.0, low_open=True)
    # the clipped norm: of all actor (critic) gradients together ("global") or of each tensor
    # on its own ("tensor", openai/maddpg's per-variable clip_by_norm)
    grad_clip_mode: str = param("global", choices=("global", "tensor"))
    action_penalty: float = param(1e-3, 0.0)  # on the actions in [-1, 1]
    logit_penalty: float | None = param(None, 0.0)  # on the pre-squash outputs
    # binary messages (bsc channel): bits collected as Gumbel samples ("gumbel") or as the argmax
    # with the OU noise flipping them ("ou"); the actor update is straight-through (hard forward,
    # relaxed gradient) or passes the relaxed value ("relaxed")
    bit_exploration: str = param("ou", choices=("ou", "gumbel"))
    bit_gradient: str = param("straight_through", choices=("straight_through", "relaxed"))
    # actor heads: "tanh" (continuous, OU exploration) or "gumbel" (the action a relaxed one-hot
    # over its dims, explored by Gumbel-softmax samples, which the env and the critic get: the
    # discrete actions of Lowe et al.) for the groups in action_head_groups (None: all; the
    # others keep tanh); a Gumbel head acts deterministically with its mode ("softmax":
    # softmax(logits / tau), the argmax one-hot when gumbel_hard) or keeps sampling ("sample",
    # as openai/maddpg evaluates)
    action_head: str = param("tanh", choices=("tanh", "gumbel"))
    action_head_groups: list[str] | None = None
    gumbel_eval: str = param("softmax", choices=("softmax", "sample"))
    gumbel_tau: float = param(1.0, 0.0, low_open=True)  # Gumbel-softmax temperature (both uses)
    # the one-hot a Gumbel head hands the env, the buffer and the critic: the soft sample itself
    # (false, openai/maddpg) or its argmax one-hot, differentiated straight-through (true)
    gumbel_hard: bool = False
    gumbel_hard_groups: list[str] | None = (
        None  # the Gumbel groups gumbel_hard applies to (None: all)
    )
    # MADDPG's target actions at s' from a Gumbel head: a fresh sample ("sample", openai/maddpg)
    # or the head's deterministic action ("mode": softmax, or the argmax one-hot when hard)
    gumbel_target: str = param("sample", choices=("sample", "mode"))
    # positive signalling (Eccles et al. 2019): a bonus of this weight on the mutual information
    # between a message group's observation and its word, H(mean p) - mean H(p) over the batch
    # (p = softmax(logits / gumbel_tau)), for the env's message groups with a Gumbel head: it
    # keeps a speaker from saying one word for every goal before anyone listens
    signalling: float = param(0.0, 0.0)
    # the networks' matrix products in float32 ("none") or bfloat16 ("bf16", AMX on recent x86
    # CPUs): faster updates of wide networks, losses within ~0.5% of float32 (docs/training.md);
    # "auto": bf16 where the device multiplies bf16 in hardware (marine_rl.config.run.native_bf16),
    # else none, resolved when the run starts (its config.yaml keeps the answer)
    autocast: str | None = param(None, choices=("none", "bf16", "auto"))

    def check(self, prefix: str = "algo.") -> None:
        """Hidden widths: a non-empty list; head groups: a non-empty list or null."""
        _check_widths(self, prefix)
        for name in ("action_head_groups", "gumbel_hard_groups"):
            if getattr(self, name) == []:
                raise ConfigError(
                    f"{prefix}{name}=[]: a non-empty list of group names, or null (all)"
                )

    def heads(self, groups: list[str], prefix: str = "algo.") -> dict[str, str]:
        """The actor head of each of the env's ``groups``: ``action_head`` for the groups in
        ``action_head_groups`` (all if null), ``"tanh"`` for the others."""
        chosen = self._groups("action_head_groups", groups, prefix)
        return {g: self.action_head if g in chosen else "tanh" for g in groups}

    def hard(self, groups: list[str], prefix: str = "algo.") -> dict[str, bool]:
        """Per group whether a Gumbel head of it hands out one-hots: ``gumbel_hard`` for the
        groups in ``gumbel_hard_groups`` (all if null)."""
        chosen = self._groups("gumbel_hard_groups", groups, prefix)
        return {g: self.gumbel_hard and g in chosen for g in groups}

    def _groups(self, name: str, groups: list[str], prefix: str) -> list[str]:
        """The groups a group-list field names (null: all), each checked to be one of ``groups``."""
        chosen = getattr(self, name)
        chosen = groups if chosen is None else chosen
        unknown = [g for g in chosen if g not in groups]
        if unknown:
            raise ConfigError(
                f"{prefix}{name}={list(chosen)!r}: {unknown[0]!r} is not a group of "
                f"this scenario, choose from {', '.join(groups)}"
            )
        return list(chosen)

    def check_resolved(self, prefix: str = "algo.") -> None:
        """After the scenario's defaults: every field they fill must have a value."""
        for name in SCENARIO_FILLED:
            if getattr(self, name) is None:
                raise ConfigError(f"{prefix}{name}=None: the scenario has no default, set it")


#: The MADDPG fields whose ``None`` means "the scenario's default".
SCENARIO_FILLED = (
    "actor_hidden",
    "critic_hidden",
    "lr_actor",
    "lr_critic",
    "batch_size",
    "updates_per_batch",
    "ou_sigma",
    "logit_penalty",
    "autocast",
)


@dataclass
class MAPPOConfig(AlgoConfig):
    """MAPPO (critics on the global state) / IPPO (``name: ippo``, critics on own observations)."""

    name: str = param("mappo", choices=("mappo", "ippo"))
    actor_hidden: list[int] = param([64, 64], 1)
    critic_hidden: list[int] = param([128, 128], 1)
    lr: float = param(5e-3, 0.0, 1.0, low_open=True)
    clip_epsilon: float = param(0.2, 0.0, 1.0, low_open=True)
    entropy_coeff: float = param(1e-3, 0.0)
    critic_coeff: float = param(1.0, 0.0, low_open=True)
    loss_critic_type: str = param("l2", choices=("l1", "l2", "smooth_l1"))
    gamma: float = param(0.95, 0.0, 1.0)
    lmbda: float = param(0.95, 0.0, 1.0)  # GAE λ
    epochs: int = param(10, 1)  # passes over each collected batch
    minibatch_size: int = param(400, 2)
    max_grad_norm: float = param(1.0, 0.0, low_open=True)
    normalize_advantage: bool = True
    value_norm: bool = True  # PopArt-normalised critic loss
    init_scale: float = param(1.0, 0.0, low_open=True)  # initial std of the pre-tanh Gaussian
    share_params: bool = True  # one actor / IPPO critic per group, shared by its agents

    def check(self, prefix: str = "algo.") -> None:
        """Hidden widths: a non-empty list."""
        _check_widths(self, prefix)


@dataclass
class PIDConfig(AlgoConfig):
    """PID baseline gains: rudder [rad] per rad of heading error, per rad/s of yaw rate."""

    name: str = param("pid", choices=("pid",))
    kp: float = param(2.0, 0.0)
    ki: float = param(0.0, 0.0)
    kd: float = param(8.0, 0.0)
