"""Shared machinery of the ship environments: batched ship state, actuators, specs, scaling.

Both scenarios are TorchRL ``EnvBase`` subclasses with ``batch_size=[num_envs]``, one
sub-TensorDict per agent group (``[num_envs, n_agents]``), ``done``/``terminated``/``truncated``
at the root and a global ``state`` for centralised critics (SPEC E1). Messages are actions; what
a group sent at step t is delivered to the listeners at t + 1 under ``(group, "message_in")``,
zeros after a reset (SPEC C1). A channel transform appended to the env corrupts those keys.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite
from torchrl.envs import EnvBase

from marine_rl.dynamics.mmg import MMG, N, U, V, initial_state, self_propulsion_revolutions
from marine_rl.dynamics.params import ShipParams
from marine_rl.errors import ConfigError, check_range

CRUISE_SPEED = 1.179  # m/s: self-propulsion point of the 7 m hull (SPEC D6); scales velocities


def message_spec(shape: tuple[int, ...], binary: bool, device, dtype) -> Bounded | Binary:
    """Spec of a received message: bits for a binary channel, else values in [-1, 1]."""
    if binary:
        return Binary(n=shape[-1], shape=shape, device=device, dtype=dtype)
    return Bounded(-1.0, 1.0, shape=shape, device=device, dtype=dtype)


def group(shape: tuple[int, ...], **leaves) -> Composite:
    """A group composite whose batch carries the agent dimension (torchrl.md §1.3)."""
    return Composite(**leaves, shape=shape)


class ShipEnvBase(EnvBase):
    """Batched ships driven by ``[n_cmd, δ_cmd] ∈ [-1, 1]²`` actions, one control step at a time.

    Subclasses build their specs, sample episodes in ``_sample_episodes(mask)`` and compute
    observations and rewards; this class holds the physics, the actuator mapping, seeding and the
    reset/step bookkeeping shared by both scenarios.
    """

    batch_locked = True

    def __init__(
        self,
        *,
        num_envs: int,
        n_ships: int,
        ship: str | ShipParams,
        control_dt: float,
        physics_dt: float,
        max_steps: int,
        compile_physics: bool = False,
        device: str | torch.device,
        dtype: torch.dtype,
        seed: int | None,
    ):
        check_range("num_envs", num_envs, 1, None)
        check_range("control_dt", control_dt, 0.0, None, low_inclusive=False)
        check_range("physics_dt", physics_dt, 0.0, control_dt, low_inclusive=False)
        check_range("max_steps", max_steps, 1, None)
        if dtype not in (torch.float32, torch.float64):
            raise ConfigError(f"dtype={dtype} is not supported: choose torch.float32 or float64")
        super().__init__(batch_size=torch.Size([int(num_envs)]), device=device)
        self.num_envs = int(num_envs)
        self.n_ships = int(n_ships)
        self.params = ship if isinstance(ship, ShipParams) else ShipParams.load(ship)
        self.model = MMG(self.params, dt=physics_dt)
        self.control_dt = float(control_dt)
        self._physics = self.model.step
        if compile_physics:  # one fused kernel per control step; same trajectories (a test)
            self._physics = torch.compile(self.model.step, dynamic=True, fullgraph=True)
        self.max_steps = int(max_steps)
        self.dtype = dtype
        self.n_cruise = self_propulsion_revolutions(self.params, CRUISE_SPEED)
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(0 if seed is None else int(seed))
        B, n = self.num_envs, self.n_ships
        self.ship_state = initial_state((B, n), dtype=dtype, device=self.device)
        self.rev_limit = torch.ones(B, n, dtype=dtype, device=self.device)  # fraction of n_max
        self.step_count = torch.zeros(B, dtype=torch.long, device=self.device)

    # ---- helpers for subclasses ---------------------------------------------------------------
    def _zeros(self, *shape: int, dtype: torch.dtype | None = None) -> torch.Tensor:
        return torch.zeros(*shape, dtype=dtype or self.dtype, device=self.device)

    def _rand(self, *shape: int) -> torch.Tensor:
        return torch.rand(*shape, generator=self.rng, dtype=self.dtype, device=self.device)

    def _done_specs(self) -> Composite:
        B = (self.num_envs, 1)
        flag = Categorical(2, shape=B, dtype=torch.bool, device=self.device)
        return Composite(
            done=flag.clone(),
            terminated=flag.clone(),
            truncated=flag.clone(),
            shape=(self.num_envs,),
            device=self.device,
        )

    def _physical_action_spec(self, n_agents: int, extra: int = 0) -> Bounded:
        return Bounded(
            -1.0,
            1.0,
            shape=(self.num_envs, n_agents, 2 + extra),
            device=self.device,
            dtype=self.dtype,
        )

    @staticmethod
    def _checked(td: TensorDictBase, key: tuple[str, str]) -> torch.Tensor:
        """The action under ``key``; a NaN or inf raises instead of poisoning the ship state."""
        action = td.get(key)
        if not torch.isfinite(action).all():
            raise ValueError(f"non-finite value in action {key!r}: actions must be finite numbers")
        return action

    def _commands(self, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Map ``[..., 2]`` actions in [-1, 1] to (δ_cmd [rad], n_cmd [rev/s]).

        a₀ → revolutions in [0, n_max·rev_limit]; a₁ → rudder in [−δ_max, δ_max].
        """
        a = action.clamp(-1.0, 1.0)
        n_cmd = 0.5 * (a[..., 0] + 1.0) * self.params.n_max * self.rev_limit
        delta_cmd = a[..., 1] * self.params.delta_max
        return delta_cmd, n_cmd

    def _advance_ships(self, delta_cmd: torch.Tensor, n_cmd: torch.Tensor) -> None:
        self.ship_state = self._physics(self.ship_state, delta_cmd, n_cmd, self.control_dt)

    def _start_ships(
        self,
        mask: torch.Tensor,
        position: torch.Tensor,
        heading: torch.Tensor,
        speed: torch.Tensor,
    ) -> None:
        """Put the ships of the envs in ``mask [B]`` in a straight run at ``speed`` [m/s]."""
        n0 = (
            torch.as_tensor(self.n_cruise, dtype=self.dtype, device=self.device)
            * speed
            / CRUISE_SPEED
        )
        fresh = initial_state(
            speed.shape,
            x=position[..., 0],
            y=position[..., 1],
            psi=heading,
            u=speed,
            n=n0,
            dtype=self.dtype,
            device=self.device,
        )
        self.ship_state = torch.where(mask.view(-1, 1, 1), fresh, self.ship_state)

    def _speed_features(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(u / U0, v / U0, drift angle β [rad]) of every ship."""
        s = self.ship_state
        beta = torch.atan2(-s[..., V], s[..., U])
        return s[..., U] / CRUISE_SPEED, s[..., V] / CRUISE_SPEED, beta

    def _rev_fraction(self) -> torch.Tensor:
        return self.ship_state[..., N] / self.params.n_max

    def _reset_mask(self, tensordict: TensorDictBase | None) -> torch.Tensor:
        if tensordict is not None and "_reset" in tensordict.keys():
            return tensordict.get("_reset").reshape(self.num_envs)
        return torch.ones(self.num_envs, dtype=torch.bool, device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        self.rng.manual_seed(0 if seed is None else int(seed))

    def _done_td(self, terminated: torch.Tensor, truncated: torch.Tensor) -> dict:
        terminated = terminated.view(self.num_envs, 1)
        truncated = truncated.view(self.num_envs, 1) & ~terminated
        return {"done": terminated | truncated, "terminated": terminated, "truncated": truncated}

    def _td(self, data: dict, group_sizes: dict[str, int]) -> TensorDict:
        """Root TensorDict whose group entries carry their agent dim (torchrl.md §1.3)."""
        B = self.num_envs
        for name, n in group_sizes.items():
            data[name] = TensorDict(data[name], batch_size=(B, n), device=self.device)
        return TensorDict(data, batch_size=self.batch_size, device=self.device)


def goal_reward(
    reached_before: torch.Tensor,
    reached: torch.Tensor,
    distance: torch.Tensor,
    r_goal: float,
    lambda_goal: float,
) -> torch.Tensor:
    """Per-ship goal reward: ``r_goal`` on arrival, ``lambda_goal``·distance [m] before, 0 after."""
    travelling = torch.where(reached, r_goal, lambda_goal * distance)
    return torch.where(reached_before, 0.0, travelling)


def angle_feature(angle: torch.Tensor) -> torch.Tensor:
    """An angle [rad] scaled to [-1, 1]."""
    return angle / math.pi
