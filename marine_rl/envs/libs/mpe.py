"""The standard benchmark: mpe2's ``simple_speaker_listener_v4`` through TorchRL.

``+scenario=mpe_speaker_listener`` trains our algorithms on the MPE cooperative-communication task
of the MADDPG paper (Lowe et al. 2017, ≈ 84% target reach for MADDPG), so our MADDPG can be checked
against published numbers. The env (:class:`MPEBatchEnv`) steps ``num_envs`` mpe2 parallel envs
as one TorchRL env, with the specs, keys and values of TorchRL's ``PettingZooWrapper`` in a
``SerialEnv`` at a fraction of its time per step:

- groups ``speaker`` (1 agent; observation 3 = goal colour; action 3 = the message) and
  ``listener`` (1 agent; observation 11 = own velocity, the three landmarks' relative positions
  and the speaker's message of the previous step; mpe2's action 5 = [no-op, −x, +x, −y, +y]).
  The listener hears the speaker through its observation, so there is no ``message_in``;
- actions: our actors emit [-1, 1]. The speaker's message is rescaled to mpe2's ``Box(0, 1)``
  (``ActionScaling``); the listener acts with its force ``(x, y)`` (:class:`PlanarMoveAction`,
  ``listener_action: xy``, the default) or with mpe2's 5 values rescaled (``listener_action:
  mpe``). A Gumbel-softmax actor head (``algo.action_head: gumbel``) emits 2p − 1 for a soft
  one-hot p, so through this rescaling mpe2 gets p itself: openai/maddpg's discrete actions.
  With ``discrete_actions: true`` mpe2 runs its ``Discrete(3)`` / ``Discrete(5)`` interface
  (``continuous_actions=False``) and gets the argmax of the same 3 / 5 values
  (:class:`ArgmaxAction`);
- reward: both agents get the team reward −‖p_listener − p_goal‖² (mpe2 ``Scenario.reward``);
  episodes are truncated after ``max_cycles`` steps and never terminate;
- a root ``"state"`` (mpe2's ``state()``: both observations, 14 values) for MAPPO's critics;
- dones: per group ``(g, "done"|"terminated"|"truncated")`` ``[n_g, 1]`` plus the root ones
  ``[1]`` that MADDPG's replay buffer and MAPPO's GAE read; a partial reset (root ``_reset``)
  draws new episodes for the envs being reset only;
- ``env.base_env`` (the :class:`MPEBatchEnv`) exposes ``max_steps`` (= ``max_cycles``),
  ``reach_distance`` and ``rng``: the numpy generators of the mpe2 envs (``get_state`` /
  ``set_state``), which the training checkpoint stores so a resumed run draws the same episodes.

Success ("target reach") is a final listener–goal distance below ``reach_distance``, the distance
being sqrt(−reward) at the last step (:meth:`MPEBatchEnv.episode_metrics`).
"""

from __future__ import annotations

from functools import partial

import numpy as np
import torch
from mpe2 import simple_speaker_listener_v4
from tensordict import TensorDict, TensorDictBase
from torchrl._utils import seed_generator  # what EnvBase.set_seed chains
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import ActionScaling, EnvBase, Transform

from marine_rl.config.scenario import MPESpeakerListenerConfig
from marine_rl.config.schema import validate
from marine_rl.envs.episodes import at_end, first_episode_end, rate, team_reward_group

GROUPS = ("speaker", "listener")

#: Entity radii set in mpe2's ``simple_speaker_listener.Scenario.make_world``.
LISTENER_SIZE = 0.075
LANDMARK_SIZE = 0.04


def mpe_distance(td: TensorDictBase) -> torch.Tensor:
    """Listener–goal distance after each step of a speaker–listener rollout: sqrt(−r) [...]."""
    reward = td.get(("next", team_reward_group(td), "reward"))[..., 0, 0]
    return reward.neg().clamp_min(0.0).sqrt()


class PlanarMoveAction(Transform):
    """The listener's force as ``(x, y)`` in [-1, 1]², sent to mpe2 as its 5 action values.

    mpe2 moves the listener with ``u = (a[2] − a[1], a[4] − a[3])`` (``a[0]`` is unused), so
    ``[0, relu(−x), relu(x), relu(−y), relu(y)]`` gives exactly ``u = (x, y)``: the same dynamics
    and reachable forces. The 5-value form is redundant (every u has many encodings, "stay" among
    them both halves at +1), which lets a tanh actor saturate its outputs where their gradients
    vanish; the planar form has one encoding per force.
    """

    def __init__(self, action_key=("listener", "action")):
        super().__init__(
            in_keys=[], out_keys=[], in_keys_inv=[action_key], out_keys_inv=[action_key]
        )
        self.action_key = action_key

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        x, y = action[..., 0:1], action[..., 1:2]
        return torch.cat(
            (
                torch.zeros_like(x),
                (-x).clamp_min(0),
                x.clamp_min(0),
                (-y).clamp_min(0),
                y.clamp_min(0),
            ),
            dim=-1,
        )

    def transform_action_spec(self, action_spec):
        if not isinstance(action_spec, Composite) or self.action_key not in action_spec.keys(
            True, True
        ):
            return action_spec
        action_spec = action_spec.clone()
        leaf = action_spec[self.action_key]
        action_spec[self.action_key] = Bounded(
            low=-1.0,
            high=1.0,
            shape=(*leaf.shape[:-1], 2),
            dtype=leaf.dtype,
            device=leaf.device,
        )
        return action_spec

    def _call(self, next_tensordict):  # the action only flows env-wards
        return next_tensordict


class ArgmaxAction(Transform):
    """Our actions ``[..., n, K]`` in [-1, 1] sent to a discrete env as their argmax: each key's
    ``Categorical(K)`` spec becomes ``Bounded(-1, 1, K)`` (a soft one-hot, 2p − 1, or any
    score vector; the argmax of 2p − 1 is that of p)."""

    def __init__(self, action_keys):
        action_keys = list(action_keys)
        super().__init__(in_keys=[], out_keys=[], in_keys_inv=action_keys, out_keys_inv=action_keys)

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        return action.argmax(-1)

    def transform_action_spec(self, action_spec):
        if not isinstance(action_spec, Composite):
            return action_spec
        action_spec = action_spec.clone()
        for key in self.in_keys_inv:
            if key in action_spec.keys(True, True):
                leaf = action_spec[key]
                action_spec[key] = Bounded(
                    low=-1.0, high=1.0, shape=(*leaf.shape, leaf.n), device=leaf.device
                )
        return action_spec

    def _call(self, next_tensordict):  # the action only flows env-wards
        return next_tensordict


AGENTS = {"speaker": "speaker_0", "listener": "listener_0"}  # group → its one mpe2 agent
OBS_DIMS = {"speaker": 3, "listener": 11}
ACTION_DIMS = {"speaker": 3, "listener": 5}


def _integrate_velocity_first(world, p_force: list) -> None:
    """openai/multiagent-particle-envs' ``World.integrate_state`` order (the MADDPG paper's
    env): v ← (1 − damping)·v + (F / m)·dt, then p ← p + v·dt, so this step's force already
    moves the entity. mpe2 moves p with the old v first. No entity here has a max speed."""
    for entity, force in zip(world.entities, p_force, strict=True):
        if not entity.movable:
            continue
        velocity = entity.state.p_vel * (1.0 - world.damping)
        if force is not None:
            velocity = velocity + (force / entity.mass) * world.dt
        entity.state.p_vel = velocity
        entity.state.p_pos = entity.state.p_pos + velocity * world.dt


def make_mpe2_env(max_cycles: int, discrete_actions: bool = False, integrator: str = "mpe2"):
    """One mpe2 ``simple_speaker_listener_v4`` parallel env that never renders;
    ``integrator="openai"``: its world integrates velocity first
    (:func:`_integrate_velocity_first`)."""
    env = simple_speaker_listener_v4.parallel_env(
        max_cycles=max_cycles, continuous_actions=not discrete_actions
    )
    # We never render: drop the 700×700 pygame surface every mpe2 env allocates (≈ 2 MB each,
    # 2 GB for a 1000-episode evaluation). With it gone, ``close()`` also skips ``pygame.quit()``.
    env.unwrapped.screen = None
    if integrator == "openai":
        world = env.unwrapped.world
        world.integrate_state = partial(_integrate_velocity_first, world)
    return env


class _NumpyGenerators:
    """``get_state`` / ``set_state`` over the numpy generators (``np_random``) of mpe2 envs:
    what draws their episodes (landmarks, start positions, goal)."""

    def __init__(self, envs: list):
        self._raws = [env.unwrapped for env in envs]

    def get_state(self) -> list[dict]:
        return [dict(raw.np_random.bit_generator.state) for raw in self._raws]

    def set_state(self, states: list[dict]) -> None:
        if len(states) != len(self._raws):
            raise ValueError(f"{len(states)} generator states for {len(self._raws)} envs")
        for raw, state in zip(self._raws, states, strict=True):
            raw.np_random.bit_generator.state = state


class SpeakerListenerTask:
    """What a speaker–listener env (mpe2's here, VMAS's twin in :mod:`marine_rl.envs.libs.vmas`)
    tells the training loop and the evaluation beyond TorchRL's specs: its groups' reward keys,
    which groups act by categorical choice or send messages, and target reach (the
    ``episode_metrics`` / ``summarize`` hooks of :func:`marine_rl.envs.make_env`, with the env's
    ``reach_distance``)."""

    reach_distance: float
    listener_action: str
    #: the groups whose action is a message (``algo.signalling``)
    message_groups = ("speaker",)

    @property
    def categorical_groups(self) -> tuple[str, ...]:
        """The groups whose action is a choice among its values (a Gumbel head's one-hot): the
        speaker's 3 words, and the listener's 5 moves unless it acts with (x, y)."""
        return GROUPS if self.listener_action == "mpe" else ("speaker",)

    @property
    def reward_keys(self) -> list:
        return [(g, "reward") for g in GROUPS]

    def episode_metrics(self, rollout: TensorDictBase) -> dict[str, torch.Tensor]:
        """Steps, final listener–goal distance and target reach of each env's first episode."""
        end = first_episode_end(rollout)
        final = at_end(mpe_distance(rollout), end)
        return {
            "steps": (end + 1).to(torch.float32),
            "final_distance": final,
            "success": final < self.reach_distance,
        }

    def summarize(self, per_episode: dict[str, torch.Tensor]) -> dict:
        """Target reach with its interval and the final distance."""
        success = rate(per_episode["success"])
        return {
            "episodes": success["n"],
            "success_rate": success["rate"],
            "success_ci95": success["ci95"],
            "final_distance_mean": float(per_episode["final_distance"].mean()),
            "final_distance_median": float(per_episode["final_distance"].median()),
            "reach_distance": self.reach_distance,
        }


class MPEBatchEnv(SpeakerListenerTask, EnvBase):
    """``num_envs`` mpe2 speaker–listener envs as one TorchRL env of batch ``[num_envs]``.

    Each mpe2 env steps through its own parallel API (mpe2 is numpy, one env at a time); the
    batch is gathered into preallocated arrays and handed out as tensors, without the per-env
    TensorDicts, spec encodings and worker bookkeeping of ``SerialEnv(PettingZooWrapper)``.
    Specs, keys, values and seeding are those of TorchRL's ``PettingZooWrapper(env,
    return_state=True)`` in a ``SerialEnv`` (``tests/envs/libs/test_mpe.py`` compares the two
    step by step): env i is seeded with the i-th seed of TorchRL's ``seed_generator`` chain, and
    a (partial) reset draws new episodes only for the envs being reset.

    Exposes what the training loop reads from ``env.base_env``: ``max_steps`` (=
    ``max_cycles``), ``reach_distance``, ``rng`` (the envs' numpy generators, ``get_state`` /
    ``set_state``: the training checkpoint stores them) and ``categorical_groups``.
    """

    def __init__(
        self,
        num_envs: int,
        max_cycles: int = 25,
        reach_distance: float = LISTENER_SIZE + LANDMARK_SIZE,
        listener_action: str = "xy",
        device: str | torch.device = "cpu",
        discrete_actions: bool = False,
        integrator: str = "mpe2",
    ):
        super().__init__(batch_size=(num_envs,), device=device)
        self.max_steps = int(max_cycles)
        self.reach_distance = float(reach_distance)
        self.listener_action = listener_action
        self.discrete_actions = discrete_actions
        self._envs = [
            make_mpe2_env(max_cycles, discrete_actions, integrator) for _ in range(num_envs)
        ]
        self._obs = {g: np.zeros((num_envs, 1, d), np.float32) for g, d in OBS_DIMS.items()}
        self._make_specs(num_envs)

    def _make_specs(self, num_envs: int) -> None:
        b = (num_envs, 1)
        self.observation_spec = Composite(
            {
                **{
                    g: Composite(observation=Unbounded((*b, d), device=self.device), shape=b)
                    for g, d in OBS_DIMS.items()
                },
                "state": Unbounded((num_envs, sum(OBS_DIMS.values())), device=self.device),
            },
            shape=(num_envs,),
        )
        if self.discrete_actions:
            action = {g: Categorical(k, b, device=self.device) for g, k in ACTION_DIMS.items()}
        else:
            action = {
                g: Bounded(0.0, 1.0, (*b, k), device=self.device) for g, k in ACTION_DIMS.items()
            }
        self.action_spec = Composite(
            {g: Composite(action=a, shape=b) for g, a in action.items()}, shape=(num_envs,)
        )
        self.reward_spec = Composite(
            {g: Composite(reward=Unbounded((*b, 1), device=self.device), shape=b) for g in GROUPS},
            shape=(num_envs,),
        )
        flags = ("done", "terminated", "truncated")
        flag = partial(Categorical, 2, dtype=torch.bool, device=self.device)
        self.done_spec = Composite(
            {
                **{k: flag((num_envs, 1)) for k in flags},
                **{g: Composite({k: flag((*b, 1)) for k in flags}, shape=b) for g in GROUPS},
            },
            shape=(num_envs,),
        )

    @classmethod
    def from_config(
        cls, cfg: MPESpeakerListenerConfig, *, num_envs: int = 1, device="cpu", **_
    ) -> MPEBatchEnv:
        """The batched env of a validated scenario config. The ship envs' other options
        (``binary_messages``, ``dtype``, ``seed``) do not apply: mpe2 has no channel, its own
        dtype and numpy seeding (``set_seed``)."""
        validate(cfg, "scenario.")
        return cls(
            num_envs,
            cfg.max_cycles,
            cfg.reach_distance,
            cfg.listener_action,
            device,
            cfg.discrete_actions,
            cfg.integrator,
        )

    def _set_seed(self, seed: int | None) -> None:
        """Env i reset with the i-th seed of TorchRL's chain (``SerialEnv.set_seed``)."""
        for i, env in enumerate(self._envs):
            self._store(i, env.reset(seed=seed)[0])
            if seed is not None:
                seed = seed_generator(seed)

    def _store(self, i: int, observations: dict) -> None:
        for g, agent in AGENTS.items():
            self._obs[g][i, 0] = observations[agent]

    def _observations(self) -> dict:
        obs = {g: torch.from_numpy(o.copy()).to(self.device) for g, o in self._obs.items()}
        state = torch.cat([obs[g][:, 0] for g in GROUPS], dim=-1)  # mpe2's state()
        return {**{(g, "observation"): o for g, o in obs.items()}, "state": state}

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if reset is None:
            which = list(range(self.batch_size[0]))
        else:
            which = reset.reshape(-1).nonzero()[:, 0].tolist()
        for i in which:  # mpe2 resets one env at a time
            self._store(i, self._envs[i].reset()[0])
        out = self._observations()
        flag = torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)
        for k in ("done", "terminated", "truncated"):
            out[k] = flag
            for g in GROUPS:
                out[(g, k)] = flag.unsqueeze(-1)
        return self._tensordict(out)

    def _tensordict(self, out: dict) -> TensorDict:
        """``out`` as a root TensorDict ``[num_envs]``, each group's entries nested
        ``[num_envs, 1]``."""
        groups = {
            g: TensorDict(
                {k[1]: v for k, v in out.items() if isinstance(k, tuple) and k[0] == g},
                batch_size=(*self.batch_size, 1),
            )
            for g in GROUPS
        }
        root = {k: v for k, v in out.items() if not isinstance(k, tuple)}
        return TensorDict({**root, **groups}, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = {g: tensordict.get((g, "action")).detach().cpu().numpy() for g in GROUPS}
        n = self.batch_size[0]
        reward = np.zeros(n, np.float32)
        terminated = np.zeros((n, len(GROUPS)), bool)
        truncated = np.zeros((n, len(GROUPS)), bool)
        for i, env in enumerate(self._envs):
            obs, rew, term, trunc, _ = env.step({AGENTS[g]: actions[g][i, 0] for g in GROUPS})
            self._store(i, obs)
            reward[i] = rew[AGENTS["listener"]]  # the team reward, the same for both agents
            terminated[i] = [term[AGENTS[g]] for g in GROUPS]
            truncated[i] = [trunc[AGENTS[g]] for g in GROUPS]
        out = self._observations()
        reward_t = torch.from_numpy(reward).to(self.device).view(n, 1, 1)
        term_t = torch.from_numpy(terminated).to(self.device)
        trunc_t = torch.from_numpy(truncated).to(self.device)
        for j, g in enumerate(GROUPS):
            out[(g, "reward")] = reward_t.clone()
            out[(g, "terminated")] = term_t[:, j].view(n, 1, 1)
            out[(g, "truncated")] = trunc_t[:, j].view(n, 1, 1)
            out[(g, "done")] = (term_t[:, j] | trunc_t[:, j]).view(n, 1, 1)
        out["terminated"] = term_t.any(-1, keepdim=True)
        out["truncated"] = trunc_t.any(-1, keepdim=True)
        out["done"] = out["terminated"] | out["truncated"]
        return self._tensordict(out)

    @property
    def rng(self) -> _NumpyGenerators:
        return _NumpyGenerators(self._envs)

    def extra_transforms(self) -> list[Transform]:
        """The actions mapped from our actors' [-1, 1] to mpe2's (rescaled, or their argmax)."""
        if self.discrete_actions:
            return [ArgmaxAction([(g, "action") for g in GROUPS])]
        actions = [ActionScaling(in_keys_inv=[("speaker", "action")])]
        if self.listener_action == "xy":
            actions.append(PlanarMoveAction(("listener", "action")))
        else:
            actions.append(ActionScaling(in_keys_inv=[("listener", "action")]))
        return actions

    def close(self, *, raise_if_closed: bool = True) -> None:
        for env in self._envs:
            env.close()
        super().close(raise_if_closed=raise_if_closed)


__all__ = [
    "ArgmaxAction",
    "MPEBatchEnv",
    "PlanarMoveAction",
    "SpeakerListenerTask",
    "make_mpe2_env",
    "mpe_distance",
]
