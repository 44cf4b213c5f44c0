"""MADDPG and IDDPG on a multi-group env (paper Algorithm 1), from TorchRL pieces.

Per group a deterministic actor (:func:`~marine_rl.algos.networks.make_actor`; a tanh or a
Gumbel-softmax head, ``algo.action_head``), a critic that is centralised (MADDPG: every group's
observations and actions) or independent (IDDPG), Ornstein–Uhlenbeck exploration per tanh group
(a Gumbel head explores by sampling), :class:`~marine_rl.algos.losses.MADDPGLoss`, soft target
updates (``SoftUpdate``) and a uniform replay buffer (``TensorDictReplayBuffer`` over
``LazyTensorStorage``). The optimisers are fused Adam; gradient clipping, target updates and
exploration annealing run without per-tensor or per-frame Python loops.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import LazyTensorStorage, RandomSampler, TensorDictReplayBuffer
from torchrl.modules import OrnsteinUhlenbeckProcessModule
from torchrl.objectives import SoftUpdate

from marine_rl.algos.fleet import FleetLayout, make_fleet_actor, make_fleet_critic
from marine_rl.algos.losses import AUTOCAST, MADDPGLoss
from marine_rl.algos.networks import action_head, group_dims, make_actor, make_critic
from marine_rl.algos.nstep import DISCOUNT_KEY, n_step_transitions
from marine_rl.config.algo import MADDPGConfig
from marine_rl.errors import ConfigError

ANNEAL_CHUNK = 1 << 16  # frames per vectorised annealing pass


class AnnealedOU(OrnsteinUhlenbeckProcessModule):
    """TorchRL's OU exploration whose ``step(frames)`` runs the per-frame annealing
    ``eps ← max(eps_end, eps − (eps_init − eps_end) / annealing_num_steps)`` as one float32
    running sum: the same eps, bit for bit, without a Python loop over frames."""

    def step(self, frames: int = 1) -> None:
        if self.annealing_num_steps <= 0 or frames < 1:
            return super().step(frames)  # TorchRL's error, or nothing to do
        delta = (self.eps_init - self.eps_end) / self.annealing_num_steps
        # TorchRL checks eps_init >= eps_end (delta >= 0): after one clamped step the clamp binds
        # for good once the unclamped float32 recurrence drops below eps_end, so run that
        # recurrence in order and clamp once
        eps, end, d = (
            _scalar(t) for t in (torch.maximum(self.eps_end, self.eps - delta), self.eps_end, delta)
        )
        minus = np.full(ANNEAL_CHUNK, -d, dtype=d.dtype)
        left = frames - 1
        while left > 0 and d > 0 and eps >= end:
            n = min(left, ANNEAL_CHUNK)
            eps = np.add.accumulate(np.concatenate((eps[None], minus[:n])))[-1]  # in order
            left -= n
        self.eps.data.fill_(float(np.maximum(eps, end)))


def _scalar(t: torch.Tensor) -> np.ndarray:
    """A one-element tensor as a 0-d numpy array of its dtype."""
    return t.detach().cpu().numpy().reshape(())


class ForeachSoftUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate`` as one ``torch._foreach_lerp_`` over the same tensors (the
    same ``lerp_`` with weight ``1 − eps`` on each target)."""

    def step(self) -> None:
        if not hasattr(self, "_pairs"):
            sources = self._sources.flatten_keys()
            targets = self._targets.flatten_keys()
            keys = list(sources.keys())
            self._pairs = (
                [targets.get(f"target_{k}") for k in keys],
                [sources.get(k).data for k in keys],
            )
        with torch.no_grad():
            torch._foreach_lerp_(*self._pairs, 1 - self.eps)


def clip_grad_per_tensor_(params: list[torch.Tensor], max_norm: float) -> None:
    """Scale each gradient on its own to norm ≤ ``max_norm``: ``g · c / max(‖g‖, c)``, TF's
    ``clip_by_norm`` per variable (openai/maddpg's ``minimize_and_clip``)."""
    grads = [p.grad for p in params if p.grad is not None]
    if grads:
        scales = torch._foreach_reciprocal(
            torch._foreach_maximum(torch._foreach_norm(grads), max_norm)
        )
        torch._foreach_mul_(scales, max_norm)
        torch._foreach_mul_(grads, scales)


class MADDPG:
    """MADDPG (centralised critics) or IDDPG (independent critics) on a multi-group env.

    ``policy`` acts deterministically; ``explore_policy`` adds Ornstein–Uhlenbeck noise per group;
    ``update(batch)`` stores a collected batch and runs the gradient steps.
    """

    trainable = True

    def __init__(self, cfg: MADDPGConfig, env, total_frames: int, device: str = "cpu"):
        self.cfg = cfg  # resolved: no None left where the scenario has a default
        self.total_frames = max(total_frames, 1)
        self.groups = group_dims(env)
        binary = getattr(env.base_env, "binary_messages", False)
        self.heads = cfg.heads(list(self.groups))
        hard = cfg.hard(list(self.groups))
        categorical = getattr(env.base_env, "categorical_groups", None)  # None: any group
        for g, head in self.heads.items():
            if head == "gumbel" and categorical is not None and g not in categorical:
                raise ConfigError(
                    f"algo.action_head='gumbel' for group {g!r}: its action here is not a "
                    f"choice among its values; allowed groups: {', '.join(categorical)} (a "
                    "speaker-listener listener's moves are one with scenario.listener_action=mpe)"
                )
        actors = {}
        for g, d in self.groups.items():
            # the talking part of the action is bits under a binary channel
            bits = 0
            if binary:
                bits = d["action"] if g == "speaker" else max(0, d["action"] - 2)
            if bits and self.heads[g] == "gumbel":
                raise ConfigError(
                    f"algo.action_head='gumbel' for group {g!r}: its messages are bits under "
                    "this channel (algo.bit_exploration drives them); leave it out of "
                    "algo.action_head_groups"
                )
            bit_options = {
                "tau": cfg.gumbel_tau,
                "sample": cfg.bit_exploration == "gumbel",
                "straight_through": cfg.bit_gradient == "straight_through",
            }
            gumbel_options = {
                "tau": cfg.gumbel_tau,
                "deterministic": cfg.gumbel_eval,
                "hard": hard[g],
                "target": cfg.gumbel_target,
            }
            if cfg.fleet:
                head = action_head(g, d["action"], self.heads[g], bits, bit_options, gumbel_options)
                actors[g] = make_fleet_actor(
                    g,
                    self.fleet_layout(env),
                    d["action"],
                    d["action"] + bits,
                    cfg.actor_hidden,
                    head,
                ).to(device)
                continue
            actors[g] = make_actor(
                g,
                d["obs"],
                d["message"],
                d["action"],
                d["n"],
                cfg.actor_hidden,
                share_params=cfg.share_params,
                binary_message_dims=bits,
                bit_options=bit_options,
                head=self.heads[g],
                gumbel_options=gumbel_options,
            ).to(device)
        if cfg.fleet:
            layout = self.fleet_layout(env)
            critics = {
                g: make_fleet_critic(g, layout, d["obs"], d["action"], cfg.critic_hidden).to(device)
                for g, d in self.groups.items()
            }
        else:
            critics = {
                g: make_critic(
                    g, self.groups, cfg.critic_hidden, centralised=cfg.name == "maddpg"
                ).to(device)
                for g in self.groups
            }
        self.policy = TensorDictSequential(*actors.values())
        anneal = cfg.noise_anneal_frames or max(1, int(0.6 * total_frames))
        # OU noise explores the tanh groups; a Gumbel head explores by its own samples
        explored = [g for g in self.groups if self.heads[g] == "tanh"]
        self.noise = {
            g: AnnealedOU(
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
            for g in explored
        }
        for g, noise in self.noise.items():
            # TorchRL keeps every OU process's state under the same root keys
            # ("_ou_prev_noise", "_ou_steps"): without this the groups would share one process
            # (and break where their action sizes differ). Each group keeps its own, at the root
            # (the collector carries root keys from step to step, not ones nested in a group).
            noise.ou._noise_key, noise.ou._steps_key = f"_ou_prev_noise_{g}", f"_ou_steps_{g}"
            noise.ou.out_keys = [noise.ou.noise_key, noise.ou.steps_key]
            noise.out_keys = [noise.ou.key, *noise.ou.out_keys]
        self.explore_policy = TensorDictSequential(
            *[
                TensorDictSequential(actors[g], self.noise[g]) if g in self.noise else actors[g]
                for g in self.groups
            ]
        )
        self.loss = MADDPGLoss(
            actors,
            critics,
            gamma=cfg.gamma,
            action_penalty=cfg.action_penalty,
            logit_penalty=cfg.logit_penalty,
            autocast=AUTOCAST[cfg.autocast],
            signalling={g: cfg.signalling for g in self._signalling_groups(env)},
        )
        self.target_updater = ForeachSoftUpdate(self.loss, tau=cfg.tau)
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
        self.optim_actor = torch.optim.Adam(self.actor_params, lr=cfg.lr_actor, fused=True)
        self.optim_critic = torch.optim.Adam(self.critic_params, lr=cfg.lr_critic, fused=True)
        # never more rows than the run collects (whole batches): the storage is allocated at once
        per_batch = env.batch_size.numel() * env.base_env.max_steps
        rows = min(cfg.buffer_size, -(-max(total_frames, 1) // per_batch) * per_batch)
        self.buffer = TensorDictReplayBuffer(
            storage=LazyTensorStorage(rows, device=device),
            sampler=RandomSampler(),
            batch_size=cfg.batch_size,
        )
        self._observed = set(env.observation_spec.keys(True, True))
        self.keys = self._transition_keys()
        self.frames = 0

    def fleet_layout(self, env) -> FleetLayout:
        """The fleet networks' input layout (``algo.fleet``): collision's one ship group only."""
        base = env.base_env
        if (
            self.cfg.name != "maddpg"
            or list(self.groups) != ["ships"]
            or not hasattr(base, "sensing")
        ):
            raise ConfigError(
                f"algo.fleet=true with {self.cfg.name} on this scenario: allowed with maddpg on "
                "collision (one group of ships)"
            )
        return FleetLayout.of_env(base)

    def _signalling_groups(self, env) -> list[str]:
        """The groups ``algo.signalling`` applies to: the env's message groups with a Gumbel
        head; a positive weight with none is a config error."""
        if not self.cfg.signalling:
            return []
        talking = getattr(env.base_env, "message_groups", ())
        groups = [g for g in talking if self.heads.get(g) == "gumbel"]
        if not groups:
            raise ConfigError(
                f"algo.signalling={self.cfg.signalling}: this env has no message group with a "
                "Gumbel head (speaker-listener's speaker with algo.action_head=gumbel); "
                "allowed 0 here"
            )
        return groups

    def _transition_keys(self) -> list:
        keys: list = []
        for g, d in self.groups.items():
            obs = [(g, "observation")] + ([(g, "message_in")] if d["message"] else [])
            obs += [(g, "present")] if (g, "present") in self._observed else []
            keys += obs + [(g, "action"), ("next", g, "reward")] + [("next", *k) for k in obs]
        keys.append(("next", "terminated"))
        return [*keys, DISCOUNT_KEY] if self.cfg.n_steps > 1 else keys

    def sample(self) -> TensorDictBase:
        """A batch as ``buffer.sample()`` draws it (its sampler, the same random rows), each
        stored transition tensor gathered with one ``index_select`` (no per-call indexing of the
        storage's TensorDict)."""
        index, _ = self.buffer.sampler.sample(self.buffer.storage, self.cfg.batch_size)
        rows = self.buffer.storage._storage  # every slot; the sampler draws filled ones
        return TensorDict(
            {k: rows.get(k).index_select(0, index) for k in self.keys}, batch_size=index.shape
        )

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Store ``batch`` and run ``updates_per_batch`` gradient steps; return mean losses."""
        if self.cfg.n_steps > 1:
            stored = [k for k in self.keys if k != DISCOUNT_KEY]
            batch = n_step_transitions(
                batch.select(*stored, ("next", "done")),
                self.cfg.n_steps,
                self.cfg.gamma,
                reward_keys=[k for k in stored if k[-1] == "reward"],
                next_keys=[k for k in stored if k[0] == "next" and k[-1] != "reward"],
            )
        self.buffer.extend(batch.select(*self.keys).reshape(-1))
        self.frames += batch.numel()
        for noise in self.noise.values():
            noise.step(batch.numel())
        if self.frames < self.cfg.warmup_frames or len(self.buffer) < self.cfg.batch_size:
            return {}
        self._anneal_lr()
        sums: dict[str, float] = {}
        for _ in range(self.cfg.updates_per_batch):
            out = self.loss(self.sample())
            value = sum(out[f"loss_value_{g}"] for g in self.groups)
            actor = sum(out[f"loss_actor_{g}"] for g in self.groups)
            self.optim_critic.zero_grad(set_to_none=True)
            self.optim_actor.zero_grad(set_to_none=True)
            (value + actor).backward()
            self._clip(self.critic_params)
            self._clip(self.actor_params)
            self.optim_critic.step()
            self.optim_actor.step()
            self.target_updater.step()
            for key, v in out.items():
                sums[key] = sums.get(key, 0.0) + float(v.detach())
        return {k: v / self.cfg.updates_per_batch for k, v in sums.items()}

    def _anneal_lr(self) -> None:
        """Both learning rates at ``1 + (lr_end − 1) · frames / total_frames`` of their
        configured values (``algo.lr_end``; a function of the frame count, so a resumed run
        continues the same schedule)."""
        if self.cfg.lr_end == 1.0:
            return
        scale = 1.0 + (self.cfg.lr_end - 1.0) * min(self.frames / self.total_frames, 1.0)
        for optim, lr in (
            (self.optim_actor, self.cfg.lr_actor),
            (self.optim_critic, self.cfg.lr_critic),
        ):
            for group in optim.param_groups:
                group["lr"] = lr * scale

    def _clip(self, params: list[torch.Tensor]) -> None:
        """Gradient clipping at ``grad_clip``: one norm over ``params`` or one per tensor."""
        if self.cfg.grad_clip_mode == "tensor":
            clip_grad_per_tensor_(params, self.cfg.grad_clip)
        else:
            torch.nn.utils.clip_grad_norm_(params, self.cfg.grad_clip, foreach=True)

    def state_dict(self) -> dict:
        """Everything needed to resume (weights, targets, optimisers, noise, counters)."""
        return {
            "loss": self.loss.state_dict(),
            "optim_actor": self.optim_actor.state_dict(),
            "optim_critic": self.optim_critic.state_dict(),
            "noise": [n.state_dict() for n in self.noise.values()],
            "frames": self.frames,
        }

    def load_weights(self, state: dict) -> None:
        """Only the networks and their targets of a :meth:`state_dict` (``experiment.init_from``);
        a :class:`ConfigError` where they do not fit."""
        try:
            self.loss.load_state_dict(state["loss"])
        except (RuntimeError, KeyError) as err:
            first = str(err).strip().splitlines()[0]
            raise ConfigError(
                f"experiment.init_from: its networks do not fit this run's ({first}); allowed a "
                "policy of the same algorithm and networks"
            ) from None

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        for optim, key in ((self.optim_actor, "optim_actor"), (self.optim_critic, "optim_critic")):
            optim.load_state_dict(state[key])
            for group in optim.param_groups:  # a checkpoint's groups bring their own flags
                group.update(foreach=None, fused=True)
        for n, s in zip(self.noise.values(), state["noise"], strict=True):
            n.load_state_dict(s)
        self.frames = state["frames"]
