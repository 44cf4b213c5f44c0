"""Scenario "collision": ships blind to each other reach their goals and pass as COLREGs require.

SPEC §A. One group ``"ships"`` [num_envs, n_ships].

- observation (scaled to O(1)): δ/δ_max, β/π, sin ψ, cos ψ, p_x/R2, p_y/R2 (position relative to
  the meeting point P), d/R2 and θ/π (distance and relative bearing of the own goal), u/U0, v/U0,
  r·L/U0; the messages received from the other ships are ``("ships", "message_in")``,
  ``(n_ships − 1)·k`` values in ship-index order (self skipped).
- action: [n_cmd, δ_cmd, message (k values)] in [-1, 1].
- reward per ship r = r_goal + r_COLREGs + r_collision (SPEC A4): r_goal as in navigation
  (the bonus on arrival, λ_goal·distance before, 0 after);
  r_COLREGs = ±``r_colregs`` for a give-way ship while its encounter label is held (from the
  onset of risk until the pair opens), + when it turned to starboard by more than
  ``turn_threshold_deg`` over the step, − otherwise; r_collision = −``r_collision`` for each ship
  that came closer than ``collision_distance`` (default L = 7 m) to another during the step
  (checked along the straight segments between steps, so fast passes are not missed). Every
  ship receives the team reward Σ_ships r.
- episode: terminated when all ships have reached their goals (latched) or, if
  ``end_on_collision``, at a collision; truncated after ``max_steps``.
- ``cooperative=False`` (paper §5.3, SPEC A5): stand-on ships hold δ = 0 and the cruise
  revolutions and act only through their messages; in head-on ship 1 is the stand-on ship.

``("ships", "info")`` carries what metrics and rendering need (policies must not read it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded

from marine_rl.dynamics.mmg import DELTA, PSI, R, U, V, X, Y
from marine_rl.envs import colregs
from marine_rl.envs.base import (
    CRUISE_SPEED,
    ShipEnvBase,
    angle_feature,
    goal_reward,
    group,
    message_spec,
)
from marine_rl.envs.encounters import EncounterConfig, sample_fleet
from marine_rl.errors import ConfigError, check_bools, check_range

OBS_DIM = 11


@dataclass
class CollisionConfig(EncounterConfig):
    """Every constructor argument of :class:`ShipCollisionEnv` except the runtime ones."""

    n_ships: int = 2
    message_dim: int = 3
    cooperative: bool = True
    ship: str = "usv7"
    control_dt: float = 4.0  # s
    physics_dt: float = 1.5  # s: RK4 substep (benchmarks/integrator_accuracy.py)
    compile_physics: bool = False  # torch.compile the MMG control step (costs ~1 min at start)
    max_steps: int = 40
    goal_radius: float = 10.0  # m
    r_goal: float = 10.0
    lambda_goal: float = -0.01  # per metre
    r_colregs: float = 0.2
    turn_threshold_deg: float = 1.0  # heading change per step that counts as a starboard turn
    r_collision: float = 10.0
    collision_distance: float | None = None  # m; None = L (2 S_r = L, paper §4.2)
    end_on_collision: bool = True

    def validate(self) -> CollisionConfig:
        """Raise :class:`ConfigError` naming the first bad field and its allowed range."""
        check_bools("", self)
        for name in ("n_ships", "message_dim", "max_steps"):
            if not isinstance(getattr(self, name), int):
                raise ConfigError(f"{name}={getattr(self, name)!r} must be an integer")
        check_range("n_ships", self.n_ships, 2, None)
        check_range("message_dim", self.message_dim, 1, None)
        check_range("max_steps", self.max_steps, 1, None)
        check_range("goal_radius", self.goal_radius, 0.0, None, low_inclusive=False)
        check_range("lambda_goal", self.lambda_goal, None, 0.0)
        check_range("r_colregs", self.r_colregs, 0.0, None)
        check_range("r_collision", self.r_collision, 0.0, None)
        check_range("turn_threshold_deg", self.turn_threshold_deg, 0.0, 90.0)
        if self.collision_distance is not None:
            check_range(
                "collision_distance", self.collision_distance, 0.0, None, low_inclusive=False
            )
        super().validate()
        return self

    def encounter_config(self) -> EncounterConfig:
        """The sampler's part of this config."""
        names = EncounterConfig.__dataclass_fields__
        return EncounterConfig(**{k: v for k, v in asdict(self).items() if k in names})


def _segment_min_distance(p0: torch.Tensor, p1: torch.Tensor) -> torch.Tensor:
    """Pairwise minimum distance [m] over a step when every ship moves on the straight segment
    from ``p0`` to ``p1`` ``[B, n, 2]`` at constant speed: ``[B, n, n]`` (diagonal = inf)."""
    d0 = p0.unsqueeze(-3) - p0.unsqueeze(-2)  # [B, n, n, 2] = p_j - p_i
    dd = (p1.unsqueeze(-3) - p1.unsqueeze(-2)) - d0
    s = (-(d0 * dd).sum(-1) / (dd * dd).sum(-1).clamp(min=1e-12)).clamp(0.0, 1.0)
    dist = torch.linalg.vector_norm(d0 + s.unsqueeze(-1) * dd, dim=-1)
    n = p0.shape[-2]
    return dist + torch.diag(torch.full((n,), math.inf, device=p0.device, dtype=p0.dtype))


class ShipCollisionEnv(ShipEnvBase):
    """Batched cooperative collision avoidance of ``n_ships`` ships (module docstring)."""

    def __init__(
        self,
        num_envs: int = 1,
        n_ships: int = 2,
        message_dim: int = 3,
        cooperative: bool = True,
        *,
        binary_messages: bool = False,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
        seed: int | None = None,
        **options,
    ):
        cfg = CollisionConfig(
            n_ships=n_ships, message_dim=message_dim, cooperative=cooperative, **options
        ).validate()
        self.cfg = cfg
        super().__init__(
            num_envs=num_envs,
            n_ships=cfg.n_ships,
            ship=cfg.ship,
            control_dt=cfg.control_dt,
            physics_dt=cfg.physics_dt,
            compile_physics=cfg.compile_physics,
            max_steps=cfg.max_steps,
            device=device,
            dtype=dtype,
            seed=seed,
        )
        self.encounter_cfg = cfg.encounter_config()
        self.message_dim = cfg.message_dim
        self.binary_messages = bool(binary_messages)
        self.collision_distance = (
            self.params.L if cfg.collision_distance is None else cfg.collision_distance
        )
        B, n, k = self.num_envs, self.n_ships, self.message_dim
        long = {"dtype": torch.long, "device": self.device}
        self.goal = self._zeros(B, n, 2)
        self.reached = torch.zeros(B, n, dtype=torch.bool, device=self.device)
        self.message_in = self._zeros(B, n, (n - 1) * k)
        self.label = torch.zeros(B, n, n, **long)
        self.role = torch.zeros(B, n, n, **long)
        self.frozen = torch.zeros(B, n, n, dtype=torch.bool, device=self.device)
        self.stand_on = torch.zeros(B, n, dtype=torch.bool, device=self.device)
        self.min_separation = self._zeros(B)
        self.collided = torch.zeros(B, dtype=torch.bool, device=self.device)
        # others[i] = indices of the ships whose messages ship i hears, in index order
        idx = torch.arange(n, device=self.device)
        self._others = torch.stack([torch.cat((idx[:i], idx[i + 1 :])) for i in range(n)])
        self.group_sizes = {"ships": n}
        self._make_specs()

    # ---- specs --------------------------------------------------------------------------------
    def _make_specs(self) -> None:
        B, n, k = self.num_envs, self.n_ships, self.message_dim
        dev, dt = self.device, self.dtype
        sh = (B, n)
        flag = Categorical(2, sh, dtype=torch.bool, device=dev)
        info = Composite(
            position=Unbounded((B, n, 2), device=dev, dtype=dt),
            heading=Unbounded(sh, device=dev, dtype=dt),
            goal=Unbounded((B, n, 2), device=dev, dtype=dt),
            distance=Unbounded(sh, device=dev, dtype=dt),
            reached=flag.clone(),
            encounter=Categorical(4, (B, n, n), dtype=torch.long, device=dev),
            role=Categorical(2, (B, n, n), dtype=torch.long, device=dev),
            give_way=flag.clone(),
            stand_on=flag.clone(),
            rudder=Unbounded(sh, device=dev, dtype=dt),
            min_separation=Unbounded(sh, device=dev, dtype=dt),
            collided=flag.clone(),
            shape=sh,
        )
        self.observation_spec = Composite(
            ships=group(
                sh,
                observation=Unbounded((B, n, OBS_DIM), device=dev, dtype=dt),
                message_in=message_spec((B, n, (n - 1) * k), self.binary_messages, dev, dt),
                info=info,
            ),
            state=Unbounded((B, n * OBS_DIM), device=dev, dtype=dt),
            shape=(B,),
            device=dev,
        )
        self.action_spec = Composite(
            ships=group(sh, action=Bounded(-1.0, 1.0, shape=(B, n, 2 + k), device=dev, dtype=dt)),
            shape=(B,),
            device=dev,
        )
        self.reward_spec = Composite(
            ships=group(sh, reward=Unbounded((B, n, 1), device=dev, dtype=dt)),
            shape=(B,),
            device=dev,
        )
        self.done_spec = self._done_specs()

    # ---- COLREGs state ------------------------------------------------------------------------
    def _velocity(self) -> torch.Tensor:
        s = self.ship_state
        c, sn = torch.cos(s[..., PSI]), torch.sin(s[..., PSI])
        return torch.stack((s[..., U] * c - s[..., V] * sn, s[..., U] * sn + s[..., V] * c), -1)

    def _update_labels(self, fresh: torch.Tensor | None = None) -> None:
        """Classify every pair, freeze labels at the onset of risk, release them once opening."""
        s = self.ship_state
        pos, vel = s[..., X : Y + 1], self._velocity()
        speed = torch.linalg.vector_norm(vel, dim=-1)
        encounter, role = colregs.classify_pairwise(pos, s[..., PSI], speed)
        dcpa, tcpa = colregs.pairwise_cpa(pos, vel)
        risk = colregs.collision_risk(dcpa, tcpa)
        release = tcpa <= 0.0
        if fresh is not None:  # envs being reset start unfrozen
            self.frozen = self.frozen & ~fresh.view(-1, 1, 1)
        out = colregs.freeze_at_onset(
            self.label, self.role, self.frozen, encounter, role, risk, release
        )
        self.label, self.role, self.frozen = out.encounter, out.role, out.frozen

    # ---- episodes -----------------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        B, n = self.num_envs, self.n_ships
        sample = sample_fleet(
            self.encounter_cfg, n, (B,), generator=self.rng, device=self.device, dtype=self.dtype
        )
        m2, m3 = mask.view(B, 1), mask.view(B, 1, 1)
        self._start_ships(mask, sample.position, sample.heading, sample.speed)
        self.goal = torch.where(m3, sample.goal, self.goal)
        self.rev_limit = torch.where(m2, sample.rev_fraction, self.rev_limit)
        self.reached = self.reached & ~m2
        self.message_in = torch.where(m3, 0.0, self.message_in)
        self.step_count = torch.where(mask, 0, self.step_count)
        self.collided = self.collided & ~mask
        p = self.ship_state[..., X : Y + 1]
        self.min_separation = torch.where(
            mask,
            torch.cdist(p, p).add(torch.eye(n, device=self.device) * 1e9).amin((-1, -2)),
            self.min_separation,
        )
        self._update_labels(fresh=mask)
        gives_way = (self.role == colregs.GIVE_WAY) & (self.label != int(colregs.Encounter.NONE))
        head_on = (self.label == int(colregs.Encounter.HEAD_ON)).any(-1)
        stand_on = ~gives_way.any(-1) | (head_on & (torch.arange(n, device=self.device) == 1))
        self.stand_on = torch.where(m2, stand_on, self.stand_on)
        no = torch.zeros(B, dtype=torch.bool, device=self.device)
        return self._td({**self._observe(), **self._done_td(no, no)}, self.group_sizes)

    def _goal_geometry(self) -> tuple[torch.Tensor, torch.Tensor]:
        s = self.ship_state
        rel = self.goal - s[..., X : Y + 1]
        dist = torch.linalg.vector_norm(rel, dim=-1)
        bearing = colregs.wrap_to_pi(torch.atan2(rel[..., 1], rel[..., 0]) - s[..., PSI])
        return bearing, dist

    def _give_way_now(self) -> torch.Tensor:
        return (
            self.frozen
            & (self.role == colregs.GIVE_WAY)
            & (self.label != int(colregs.Encounter.NONE))
        ).any(-1)

    def _observe(self) -> dict:
        B, n = self.num_envs, self.n_ships
        s = self.ship_state
        u, v, beta = self._speed_features()
        bearing, dist = self._goal_geometry()
        scale = self.encounter_cfg.r2
        obs = torch.stack(
            (
                s[..., DELTA] / self.params.delta_max,
                angle_feature(beta),
                torch.sin(s[..., PSI]),
                torch.cos(s[..., PSI]),
                s[..., X] / scale,
                s[..., Y] / scale,
                dist / scale,
                angle_feature(bearing),
                u,
                v,
                s[..., R] * self.params.L / CRUISE_SPEED,
            ),
            dim=-1,
        )
        per_env = self.min_separation.view(B, 1).expand(B, n)
        return {
            "ships": {
                "observation": obs,
                "message_in": self.message_in,
                "info": {
                    "position": s[..., X : Y + 1],
                    "heading": s[..., PSI],
                    "goal": self.goal,
                    "distance": dist,
                    "reached": self.reached,
                    "encounter": self.label,
                    "role": self.role,
                    "give_way": self._give_way_now(),
                    "stand_on": self.stand_on,
                    "rudder": s[..., DELTA],
                    "min_separation": per_env,
                    "collided": self.collided.view(B, 1).expand(B, n),
                },
            },
            "state": obs.reshape(B, n * OBS_DIM),
        }

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        B, n, k, cfg = self.num_envs, self.n_ships, self.message_dim, self.cfg
        action = self._checked(tensordict, ("ships", "action"))
        delta_cmd, n_cmd = self._commands(action[..., :2])
        if not cfg.cooperative:
            hold = self.stand_on
            delta_cmd = torch.where(hold, 0.0, delta_cmd)
            n_cmd = torch.where(hold, self.n_cruise * self.rev_limit, n_cmd)
        give_way = self._give_way_now()
        p0, psi0 = self.ship_state[..., X : Y + 1], self.ship_state[..., PSI]
        self._advance_ships(delta_cmd, n_cmd)
        self.step_count = self.step_count + 1

        message = action[..., 2:].clamp(-1.0, 1.0)
        if self.binary_messages:
            message = (message > 0).to(self.dtype)
        self.message_in = message[:, self._others].reshape(B, n, (n - 1) * k)

        p1, psi1 = self.ship_state[..., X : Y + 1], self.ship_state[..., PSI]
        pair_min = _segment_min_distance(p0, p1)
        hit = (pair_min < self.collision_distance).any(-1)  # [B, n]
        self.collided = self.collided | hit.any(-1)
        self.min_separation = torch.minimum(self.min_separation, pair_min.amin((-1, -2)))
        _, dist = self._goal_geometry()
        before = self.reached
        self.reached = self.reached | (dist < cfg.goal_radius)

        turned = colregs.wrap_to_pi(psi1 - psi0)
        starboard = turned > math.radians(cfg.turn_threshold_deg)
        r_colregs = torch.where(
            give_way, torch.where(starboard, cfg.r_colregs, -cfg.r_colregs), 0.0
        )
        r_goal = goal_reward(before, self.reached, dist, cfg.r_goal, cfg.lambda_goal)
        per_ship = r_goal + r_colregs - cfg.r_collision * hit.to(self.dtype)
        team = per_ship.sum(-1, keepdim=True)
        self._update_labels()

        terminated = self.reached.all(-1) | (self.collided & cfg.end_on_collision)
        truncated = self.step_count >= self.max_steps
        out = self._observe()
        out["ships"]["reward"] = team.unsqueeze(-1).expand(B, n, 1)
        return self._td({**out, **self._done_td(terminated, truncated)}, self.group_sizes)
