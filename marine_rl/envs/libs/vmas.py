"""The batched twin of the standard benchmark: speaker–listener on VMAS, through TorchRL.

``+scenario=vmas_speaker_listener`` is ``+scenario=mpe_speaker_listener``
(:mod:`marine_rl.envs.libs.mpe`) on VMAS's vectorised simulator: TorchRL's ``VmasEnv`` steps all
``num_envs`` envs as one batch of tensors, where mpe2 steps each in Python. Same groups, keys,
action conventions, reward, reach definition and metrics, so every algorithm runs on both and
their numbers compare:

- groups ``speaker`` (observation 3 = goal colour; action 3 = the message in [-1, 1], sent as
  VMAS's comm action in [0, 1] with its 2 unused physical dims zero: :class:`SpeakerMessage`)
  and ``listener`` (observation 11 = own velocity, the landmarks' relative positions, the
  speaker's message; action (x, y) in [-1, 1]², ``listener_action: xy``, or mpe2's 5 values,
  ``mpe``: :class:`FiveValueMove`); a root ``"state"`` (both observations, speaker first, 14
  values, as mpe2's ``state()``) for MAPPO;
- physics: VMAS's, with mpe2's constants (dt 0.1, damping 0.25, mass 1, the listener's force
  5 · u for u in [-1, 1]², mpe2's ``sensitivity``), entity sizes 0.075 / 0.04, positions
  uniform in [-1, 1]²;
- reward: both agents −‖p_listener − p_goal‖², episodes truncated after ``max_cycles`` steps
  (``StepCounter``), never terminated; done/terminated/truncated at the root only.

VMAS's own ``simple_speaker_listener`` differs from mpe2 in three ways that change the task, so
this module has its own scenario, :class:`SpeakerListenerScenario`, on VMAS's simulator classes:
there the goal landmark is drawn once per batch (the same for every env, kept on per-env
resets), the reward is −2 × the distance (Euclidean, summed over both agents), and the
listener's force is u itself (1/5 of mpe2's).
"""

from __future__ import annotations

import torch
from torchrl.data import Bounded, Composite
from torchrl.envs import CatTensors, FlattenObservation, StepCounter, Transform, VmasEnv
from vmas.simulator.core import Agent, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario
from vmas.simulator.utils import ScenarioUtils

from marine_rl.config.scenario import VmasSpeakerListenerConfig
from marine_rl.config.schema import validate
from marine_rl.envs.libs.mpe import (
    GROUPS,
    LANDMARK_SIZE,
    LISTENER_SIZE,
    SpeakerListenerTask,
)

#: Landmark colours of mpe2's ``simple_speaker_listener`` (red, green, blue): the speaker's
#: observation of the goal.
LANDMARK_COLOURS = ((0.65, 0.15, 0.15), (0.15, 0.65, 0.15), (0.15, 0.15, 0.65))
#: mpe2's action ``sensitivity``: the listener's force per unit of u.
SENSITIVITY = 5.0


class SpeakerListenerScenario(BaseScenario):
    """mpe2's speaker–listener task on VMAS's simulator, batched: one goal landmark per env,
    drawn at every (partial) reset from the scenario's own torch ``generator`` (VMAS's seeded
    RNG state is one per process, shared by every VMAS env: seeding the evaluation env would
    replay the training env's episodes)."""

    def make_world(self, batch_dim: int, device: torch.device, **kwargs) -> World:
        ScenarioUtils.check_kwargs_consumed(kwargs)
        world = World(batch_dim, device, dim_c=3)  # VMAS's dt 0.1 and drag 0.25 are mpe2's
        self.speaker = Agent(
            "speaker_0", Sphere(LISTENER_SIZE), movable=False, collide=False, silent=False
        )
        self.listener = Agent(
            "listener_0", Sphere(LISTENER_SIZE), collide=False, u_multiplier=SENSITIVITY
        )
        world.add_agent(self.speaker)
        world.add_agent(self.listener)
        for i in range(len(LANDMARK_COLOURS)):
            world.add_landmark(Landmark(f"landmark_{i}", Sphere(LANDMARK_SIZE), collide=False))
        self.colours = torch.tensor(LANDMARK_COLOURS, device=device)
        self.goal = torch.zeros(batch_dim, dtype=torch.long, device=device)
        self.generator = torch.Generator(device)
        return world

    def reset_world_at(self, env_index: int | None = None) -> None:
        """New goal and positions (uniform in [-1, 1]²) for every env or for ``env_index``."""
        n = self.world.batch_dim if env_index is None else 1
        device = self.world.device
        goal = torch.randint(len(LANDMARK_COLOURS), (n,), device=device, generator=self.generator)
        if env_index is None:
            self.goal = goal
        else:
            self.goal[env_index] = goal[0]
        entities = self.world.agents + self.world.landmarks
        positions = torch.empty(len(entities), n, self.world.dim_p, device=device)
        positions.uniform_(-1, 1, generator=self.generator)
        for entity, pos in zip(entities, positions, strict=True):
            entity.set_pos(pos, batch_index=env_index)

    def _goal_position(self) -> torch.Tensor:
        landmarks = torch.stack([lm.state.pos for lm in self.world.landmarks], dim=1)
        return landmarks[torch.arange(self.world.batch_dim, device=self.world.device), self.goal]

    def observation(self, agent: Agent) -> torch.Tensor:
        """Speaker: the goal's colour [B, 3]. Listener: velocity, landmarks relative to it,
        the speaker's message [B, 11] (mpe2's order)."""
        if agent is self.speaker:
            return self.colours[self.goal]
        relative = [lm.state.pos - agent.state.pos for lm in self.world.landmarks]
        return torch.cat([agent.state.vel, *relative, self.speaker.state.c], dim=-1)

    def reward(self, agent: Agent) -> torch.Tensor:
        """Both agents: −‖p_listener − p_goal‖² [B] (mpe2's team reward)."""
        return -(self.listener.state.pos - self._goal_position()).square().sum(-1)


class SpeakerMessage(Transform):
    """The speaker's message ``[..., 3]`` in [-1, 1], sent as VMAS's ``[..., 5]`` action:
    two unused physical dims (the speaker does not move) set to 0, then the comm values
    (m + 1) / 2 in [0, 1] (mpe2's ``Box(0, 1)`` message)."""

    def __init__(self, action_key=("speaker", "action")):
        super().__init__(
            in_keys=[], out_keys=[], in_keys_inv=[action_key], out_keys_inv=[action_key]
        )
        self.action_key = action_key

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        zeros = torch.zeros_like(action[..., :2])
        return torch.cat((zeros, (action + 1.0) / 2.0), dim=-1)

    def transform_action_spec(self, action_spec):
        return _resized(action_spec, self.action_key, 3)

    def _call(self, next_tensordict):  # the action only flows env-wards
        return next_tensordict


class FiveValueMove(Transform):
    """The listener's mpe2-style 5 values ``a`` in [-1, 1] ([no-op, −x, +x, −y, +y]), rescaled
    to p = (a + 1) / 2 in [0, 1] and sent as VMAS's force direction u = (p₂ − p₁, p₄ − p₃), as
    mpe2 moves its listener."""

    def __init__(self, action_key=("listener", "action")):
        super().__init__(
            in_keys=[], out_keys=[], in_keys_inv=[action_key], out_keys_inv=[action_key]
        )
        self.action_key = action_key

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        return torch.stack(
            ((action[..., 2] - action[..., 1]) / 2.0, (action[..., 4] - action[..., 3]) / 2.0),
            dim=-1,
        )

    def transform_action_spec(self, action_spec):
        return _resized(action_spec, self.action_key, 5)

    def _call(self, next_tensordict):
        return next_tensordict


def _resized(action_spec, key, size: int):
    """``action_spec`` with leaf ``key`` replaced by ``Bounded(-1, 1)`` of ``size`` values."""
    if not isinstance(action_spec, Composite) or key not in action_spec.keys(True, True):
        return action_spec
    action_spec = action_spec.clone()
    leaf = action_spec[key]
    action_spec[key] = Bounded(
        low=-1.0, high=1.0, shape=(*leaf.shape[:-1], size), dtype=leaf.dtype, device=leaf.device
    )
    return action_spec


class VmasSpeakerListenerEnv(SpeakerListenerTask, VmasEnv):
    """``num_envs`` speaker–listener envs on VMAS (:class:`SpeakerListenerScenario`), with the
    attributes the training loop reads from ``env.base_env`` (``max_steps``,
    ``reach_distance``, ``rng``) and the task hooks of
    :class:`~marine_rl.envs.libs.mpe.SpeakerListenerTask`."""

    def __init__(
        self,
        num_envs: int,
        max_cycles: int = 25,
        reach_distance: float = LISTENER_SIZE + LANDMARK_SIZE,
        listener_action: str = "xy",
        device: str | torch.device = "cpu",
    ):
        super().__init__(
            SpeakerListenerScenario(),
            num_envs=num_envs,
            device=device,
            continuous_actions=True,
            clamp_actions=True,  # exploration noise past the bounds is clipped, as mpe2 does
        )
        self.max_steps = int(max_cycles)
        self.reach_distance = float(reach_distance)
        self.listener_action = listener_action

    @classmethod
    def from_config(
        cls, cfg: VmasSpeakerListenerConfig, *, num_envs: int = 1, device="cpu", **_
    ) -> VmasSpeakerListenerEnv:
        """The batched env of a validated scenario config (no channel: the message is part of
        the listener's observation; VMAS's float32 and its own seeding)."""
        validate(cfg, "scenario.")
        return cls(num_envs, cfg.max_cycles, cfg.reach_distance, cfg.listener_action, device)

    @property
    def rng(self) -> torch.Generator:
        """What draws the episodes (``get_state`` / ``set_state``: the checkpoint's)."""
        return self._env.scenario.generator

    def _set_seed(self, seed: int | None) -> None:
        super()._set_seed(seed)
        if seed is None:
            self._env.scenario.generator.seed()
        else:
            self._env.scenario.generator.manual_seed(seed)

    def extra_transforms(self) -> list[Transform]:
        """Our actions to VMAS's, the episode's truncation and the root ``"state"``."""
        actions: list[Transform] = [SpeakerMessage()]
        if self.listener_action == "mpe":
            actions.append(FiveValueMove())
        state_keys = [(g, "observation") for g in GROUPS]
        return [
            *actions,
            StepCounter(self.max_steps),
            CatTensors(state_keys, "state", del_keys=False, sort=False),
            FlattenObservation(-2, -1, in_keys=["state"]),
        ]


__all__ = [
    "FiveValueMove",
    "SpeakerListenerScenario",
    "SpeakerMessage",
    "VmasSpeakerListenerEnv",
]
