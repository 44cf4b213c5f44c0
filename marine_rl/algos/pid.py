"""PID baseline (paper §5.1) as a TensorDict policy.

The rudder follows a PID law on the heading error to the goal, e = θ (relative bearing of the
goal, + to starboard): δ_cmd = K_p e + K_i ∫e dt − K_d r, where the derivative of the error is
taken as −r (the bearing of a distant goal changes at minus the yaw rate, which the ship
observes directly instead of differencing a noisy bearing). The propeller runs at the maximum.

It reads only what the agents observe: in navigation the target comes from the speaker's
one-hot observation (the PID "knows the true target"), or, with ``target="random"``, a landmark
drawn uniformly per episode (the chance baseline, ≈ 1/M success); in collision the ship's own goal
bearing (it ignores the other ships). Messages are zeros.

The integral term and the random target keep per-env state, reset where the root ``is_init``
flag is set (add ``torchrl.envs.InitTracker()`` to the env); with K_i = 0 and the true target the
policy is stateless.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from marine_rl.config.algo import PIDConfig
from marine_rl.envs.base import ShipEnvBase


class PIDPolicy(TensorDictModuleBase):
    """Goal-seeking PID for :class:`ShipNavigationEnv` or :class:`ShipCollisionEnv`.

    Gains act on angles in radians and r in rad/s; the output rudder is clipped to ±δ_max.
    """

    def __init__(
        self,
        env: ShipEnvBase,
        kp: float = 2.0,
        ki: float = 0.0,
        kd: float = 8.0,
        target: str = "true",
        seed: int = 0,
    ):
        super().__init__()
        if target not in ("true", "random"):
            raise ValueError(f"target={target!r}: choose 'true' or 'random'")
        self.navigation = "speaker" in env.group_sizes  # the target comes from the speaker
        if target == "random" and not self.navigation:
            raise ValueError("target='random' exists only for the navigation scenario")
        self.kp, self.ki, self.kd = kp, ki, kd
        self.target = target
        self.params = env.params
        self.cruise_speed = env.cruise_speed
        layout = env.observation_layout
        self._bearing = layout["bearing" if self.navigation else "goal_bearing"]
        self._yaw_rate = layout["r"].start
        self.control_dt = env.control_dt
        self.n_ships = env.n_ships
        self.n_landmarks = getattr(env, "n_landmarks", 0)
        self.msg_dim = env.message_dim
        self.generator = torch.Generator(device=env.device).manual_seed(seed)
        self.stateful = ki != 0.0 or target == "random"
        self.in_keys = [("ships", "observation")]
        if self.navigation:
            self.in_keys.append(("speaker", "observation"))
        if self.stateful:
            self.in_keys.append("is_init")
        self.out_keys = [("ships", "action")] + ([("speaker", "action")] if self.navigation else [])
        self._integral: torch.Tensor | None = None
        self._choice: torch.Tensor | None = None

    def _heading_error(self, td: TensorDictBase, obs: torch.Tensor) -> torch.Tensor:
        bearings = obs[..., self._bearing] * math.pi  # [..., n, M] (M = 1: the own goal)
        if not self.navigation:
            return bearings[..., 0]
        M = self.n_landmarks
        if self.target == "true":
            onehot = td.get(("speaker", "observation")).reshape(*obs.shape[:-1], M)
            index = onehot.argmax(-1, keepdim=True)
        else:
            index = self._choice.unsqueeze(-1)
        return bearings.gather(-1, index).squeeze(-1)

    def _refresh_state(self, td: TensorDictBase, like: torch.Tensor) -> None:
        if self._integral is None or self._integral.shape != like.shape:
            self._integral = torch.zeros_like(like)
            self._choice = torch.zeros(like.shape, dtype=torch.long, device=like.device)
        init = td.get("is_init").reshape(*like.shape[:-1], 1).expand_as(like)
        self._integral = torch.where(init, 0.0, self._integral)
        if self.target == "random":
            fresh = torch.randint(
                self.n_landmarks, like.shape, generator=self.generator, device=like.device
            )
            self._choice = torch.where(init, fresh, self._choice)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get(("ships", "observation"))
        if self.stateful:
            self._refresh_state(tensordict, obs[..., 0])
        error = self._heading_error(tensordict, obs)
        r = obs[..., self._yaw_rate] * self.cruise_speed / self.params.L  # undo r·L/U0
        rudder = self.kp * error - self.kd * r
        if self.ki:
            self._integral = self._integral + error * self.control_dt
            rudder = rudder + self.ki * self._integral
        rudder = (rudder / self.params.delta_max).clamp(-1.0, 1.0)
        full = torch.ones_like(rudder)
        physical = torch.stack((full, rudder), dim=-1)
        if self.navigation:
            tensordict.set(("ships", "action"), physical)
            speaker_shape = (*obs.shape[:-2], 1, self.msg_dim)
            tensordict.set(("speaker", "action"), obs.new_zeros(speaker_shape))
        else:
            message = obs.new_zeros(*obs.shape[:-1], self.msg_dim)
            tensordict.set(("ships", "action"), torch.cat((physical, message), dim=-1))
        return tensordict


class PIDAlgorithm:
    """The PID baseline behind the algorithm interface: nothing to train."""

    trainable = False
    buffer = None

    def __init__(self, cfg: PIDConfig, env, total_frames: int, device: str = "cpu"):
        self.policy = PIDPolicy(env.base_env, kp=cfg.kp, ki=cfg.ki, kd=cfg.kd)
        self.explore_policy = self.policy
        self.frames = 0

    def update(self, batch) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict:
        return {"frames": self.frames}

    def load_state_dict(self, state: dict) -> None:
        self.frames = state["frames"]
