"""A worked example of a new scenario, "goal_run": every ship sails alone to a goal ahead.

One file holds the schema and the env; one ``register_scenario`` call (the last lines) makes
``make_env("goal_run")``, ``Experiment``, the PID baseline and the evaluation JSON work for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded

from marine_rl.config.registry import Scenario, register_scenario
from marine_rl.config.scenario import ShipScenarioConfig
from marine_rl.config.schema import param, validate
from marine_rl.dynamics.mmg import PSI, R, X, Y
from marine_rl.envs.base import ShipEnvBase, angle_feature, goal_reward, group, message_spec
from marine_rl.envs.episodes import at_end, first_episode_end, path_length, rate_summary
from marine_rl.maritime.colregs import wrap_to_pi


@dataclass
class GoalRunConfig(ShipScenarioConfig):
    """Ships start at the origin heading north; goals lie ``distance`` m ahead ± ``spread_deg``."""

    name: str = "goal_run"
    n_ships: int = param(1, 1)
    control_dt: float = param(3.0, 0.0, low_open=True)
    max_steps: int = param(25, 1)
    distance: float = param(40.0, 10.0)  # m
    spread_deg: float = param(30.0, 0.0, 90.0)


class GoalRunEnv(ShipEnvBase):
    """Ships observe (u, v, r, goal bearing and distance); they do not talk (one zero message)."""

    def __init__(
        self,
        num_envs=1,
        *,
        binary_messages=False,
        device="cpu",
        dtype=torch.float32,
        seed=None,
        **options,
    ):
        cfg = validate(GoalRunConfig(**options), "scenario.")
        super().__init__(cfg, num_envs=num_envs, device=device, dtype=dtype, seed=seed)
        B, n = self.num_envs, self.n_ships
        self.goal, self.message_in = self._zeros(B, n, 2), self._zeros(B, n, 1)
        self.message_dim = 0  # what the PID baseline sends: nothing
        self.reached = torch.zeros(B, n, dtype=torch.bool, device=self.device)
        self.group_sizes = {"ships": n}
        sh, dd = (B, n), self._dd
        info = Composite(
            position=Unbounded((B, n, 2), **dd),
            heading=Unbounded(sh, **dd),
            velocity=Unbounded((B, n, 2), **dd),
            distance=Unbounded(sh, **dd),
            reached=Categorical(2, sh, dtype=torch.bool, device=self.device),
            shape=sh,
        )
        self.observation_spec = Composite(
            ships=group(
                sh,
                observation=Unbounded((B, n, self.ship_obs_dim), **dd),
                message_in=message_spec((B, n, 1), False, self.device, self.dtype),
                info=info,
            ),
            state=Unbounded((B, n * self.ship_obs_dim), **dd),
            shape=(B,),
            device=self.device,
        )
        self.action_spec = Composite(
            ships=group(sh, action=self._physical_action_spec(n)), shape=(B,), device=self.device
        )
        self.reward_spec, self.done_spec = self._reward_specs(), self._done_specs()

    def _observation_fields(self):
        return [("u", 1), ("v", 1), ("r", 1), ("goal_bearing", 1), ("goal_distance", 1)]

    def _goal(self):
        rel = self.goal - self.ship_state[..., X : Y + 1]
        bearing = wrap_to_pi(torch.atan2(rel[..., 1], rel[..., 0]) - self.ship_state[..., PSI])
        return bearing, torch.linalg.vector_norm(rel, dim=-1)

    def _start_episodes(self, mask):
        cfg, B, n = self.cfg, self.num_envs, self.n_ships
        angle = (self._rand(B, n) * 2 - 1) * math.radians(cfg.spread_deg)
        goal = cfg.distance * torch.stack((torch.cos(angle), torch.sin(angle)), -1)
        self.goal = torch.where(mask.view(B, 1, 1), goal, self.goal)
        zeros = self._zeros(B, n)
        self._start_ships(mask, self._zeros(B, n, 2), zeros, zeros + self.cruise_speed / 2)
        self.reached = self.reached & ~mask.view(B, 1)

    def _deliver_messages(self, actions):
        pass  # silent ships: message_in stays zero

    def _advance_episode(self, before):
        _, dist = self._goal()
        reached_before, self.reached = self.reached, self.reached | (dist < self.cfg.goal_radius)
        return goal_reward(
            reached_before, self.reached, dist, self.cfg.r_goal, self.cfg.lambda_goal
        )

    def _terminated(self):
        return self.reached.all(-1)

    def _observe(self):
        u, v, _ = self._speed_features()
        bearing, dist = self._goal()
        s = self.ship_state
        obs = self._pack(
            {
                "u": u,
                "v": v,
                "r": s[..., R] * self.params.L / self.cruise_speed,
                "goal_bearing": angle_feature(bearing),
                "goal_distance": dist / self.cfg.distance,
            }
        )
        info = {
            "position": s[..., X : Y + 1],
            "heading": s[..., PSI],
            "velocity": self._velocity(),
            "distance": dist,
            "reached": self.reached,
        }
        return {
            "ships": {"observation": obs, "message_in": self.message_in, "info": info},
            "state": obs.reshape(self.num_envs, -1),
        }

    def episode_metrics(self, rollout: TensorDictBase):
        end = first_episode_end(rollout)
        info = rollout.get(("next", "ships", "info"))
        return {
            "steps": (end + 1).float(),
            "final_distance": at_end(info.get("distance"), end),
            "path_length": path_length(rollout, end),
            "success": at_end(info.get("reached"), end).all(-1),
        }

    @staticmethod
    def summarize(per_episode):
        return rate_summary(per_episode)


register_scenario(
    Scenario(
        "goal_run",
        GoalRunConfig,
        f"{__name__}:GoalRunEnv",
        channel="perfect",
        frames=50_000,
        num_envs=32,
    )
)
