"""Scenario "collision": ships blind to each other reach their goals and pass as COLREGs require.

One group ``"ships"`` [num_envs, n_ships].

- observation (scaled to O(1)): δ/δ_max, β/π, sin ψ, cos ψ, p_x/R2, p_y/R2 (position relative to
  the meeting point P), d/R2 and θ/π (distance and relative bearing of the own goal), u/U0, v/U0,
  r·L/U0; the messages received from the other ships are ``("ships", "message_in")``,
  ``(n_ships − 1)·k`` values in ship-index order (self skipped).
- action: [n_cmd, δ_cmd, message (k values)] in [-1, 1].
- reward per ship r = r_goal + r_COLREGs + r_collision: r_goal as in navigation
  (the bonus on arrival, λ_goal·distance before, 0 after);
  r_COLREGs = ±``r_colregs`` for a give-way ship while its encounter label is held (from the
  onset of risk until the pair opens), + when it turned to starboard by more than
  ``turn_threshold_deg`` over the step, − otherwise; r_collision = −``r_collision`` for each ship
  that came closer than ``collision_distance`` (default L = 7 m) to another during the step
  (checked along the straight segments between steps, so fast passes are not missed). Every
  ship receives the team reward Σ_ships r.
- episode: terminated when all ships have reached their goals (latched) or, if
  ``end_on_collision``, at a collision; truncated after ``max_steps``.
- ``cooperative=False`` (paper §5.3): stand-on ships hold δ = 0 and the cruise
  revolutions and act only through their messages; in head-on ship 1 is the stand-on ship.

``("ships", "info")`` carries what metrics and rendering need (policies must not read it).
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded

from marine_rl.config.scenario import CollisionConfig
from marine_rl.config.schema import validate
from marine_rl.dynamics.mmg import DELTA, PSI, R, X, Y
from marine_rl.envs.base import ShipEnvBase, angle_feature, goal_reward, group, message_spec
from marine_rl.envs.episodes import at_end, first_episode_end, path_length, rate, rate_summary
from marine_rl.maritime import colregs
from marine_rl.maritime.encounters import sample_fleet

#: Encounter code -> name in the evaluation JSON.
ENCOUNTER_NAMES = {
    int(colregs.Encounter.HEAD_ON): "head_on",
    int(colregs.Encounter.CROSSING): "crossing",
    int(colregs.Encounter.OVERTAKING): "overtaking",
}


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
        )
        super().__init__(
            validate(cfg, "scenario."), num_envs=num_envs, device=device, dtype=dtype, seed=seed
        )
        self.encounter_cfg = replace(cfg.encounter_config(), speed=cfg.speed or self.cruise_speed)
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
    def _observation_fields(self) -> list[tuple[str, int]]:
        names = ("delta", "beta", "sin_psi", "cos_psi", "x", "y", "goal_distance", "goal_bearing")
        return [(name, 1) for name in (*names, "u", "v", "r")]

    def _make_specs(self) -> None:
        B, n, k = self.num_envs, self.n_ships, self.message_dim
        dev, dt = self.device, self.dtype
        sh = (B, n)
        flag = Categorical(2, sh, dtype=torch.bool, device=dev)
        info = Composite(
            position=Unbounded((B, n, 2), device=dev, dtype=dt),
            heading=Unbounded(sh, device=dev, dtype=dt),
            velocity=Unbounded((B, n, 2), device=dev, dtype=dt),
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
                observation=Unbounded((B, n, self.ship_obs_dim), device=dev, dtype=dt),
                message_in=message_spec((B, n, (n - 1) * k), self.binary_messages, dev, dt),
                info=info,
            ),
            state=Unbounded((B, n * self.ship_obs_dim), device=dev, dtype=dt),
            shape=(B,),
            device=dev,
        )
        self.action_spec = Composite(
            ships=group(sh, action=Bounded(-1.0, 1.0, shape=(B, n, 2 + k), device=dev, dtype=dt)),
            shape=(B,),
            device=dev,
        )
        self.reward_spec = self._reward_specs()
        self.done_spec = self._done_specs()

    # ---- COLREGs state ------------------------------------------------------------------------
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
    def _start_episodes(self, mask: torch.Tensor) -> None:
        B, n = self.num_envs, self.n_ships
        sample = sample_fleet(
            self.encounter_cfg, n, (B,), generator=self.rng, device=self.device, dtype=self.dtype
        )
        m2, m3 = mask.view(B, 1), mask.view(B, 1, 1)
        self._start_ships(mask, sample.position, sample.heading, sample.speed)
        self.goal = torch.where(m3, sample.goal, self.goal)
        self.rev_limit = torch.where(m2, sample.rev_fraction, self.rev_limit)
        self.reached = self.reached & ~m2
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
        obs = self._pack(
            {
                "delta": s[..., DELTA] / self.params.delta_max,
                "beta": angle_feature(beta),
                "sin_psi": torch.sin(s[..., PSI]),
                "cos_psi": torch.cos(s[..., PSI]),
                "x": s[..., X] / scale,
                "y": s[..., Y] / scale,
                "goal_distance": dist / scale,
                "goal_bearing": angle_feature(bearing),
                "u": u,
                "v": v,
                "r": s[..., R] * self.params.L / self.cruise_speed,
            }
        )
        per_env = self.min_separation.view(B, 1).expand(B, n)
        return {
            "ships": {
                "observation": obs,
                "message_in": self.message_in,
                "info": {
                    "position": s[..., X : Y + 1],
                    "heading": s[..., PSI],
                    "velocity": self._velocity(),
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
            "state": obs.reshape(B, n * self.ship_obs_dim),
        }

    def _hold_commands(
        self, delta_cmd: torch.Tensor, n_cmd: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        if self.cfg.cooperative:
            return delta_cmd, n_cmd
        hold = self.stand_on  # non-cooperative: stand-on ships keep δ = 0 and cruise revolutions
        return torch.where(hold, 0.0, delta_cmd), torch.where(
            hold, self.n_cruise * self.rev_limit, n_cmd
        )

    def _before_physics(self) -> dict[str, torch.Tensor]:
        s = self.ship_state
        return {"give_way": self._give_way_now(), "position": s[..., X : Y + 1], "psi": s[..., PSI]}

    def _deliver_messages(self, actions: dict[str, torch.Tensor]) -> None:
        B, n, k = self.num_envs, self.n_ships, self.message_dim
        message = actions["ships"][..., 2:].clamp(-1.0, 1.0)
        if self.binary_messages:
            message = (message > 0).to(self.dtype)
        self.message_in = message[:, self._others].reshape(B, n, (n - 1) * k)

    def _advance_episode(self, before: dict[str, torch.Tensor]) -> torch.Tensor:
        cfg = self.cfg
        p1, psi1 = self.ship_state[..., X : Y + 1], self.ship_state[..., PSI]
        pair_min = _segment_min_distance(before["position"], p1)
        hit = (pair_min < self.collision_distance).any(-1)  # [B, n]
        self.collided = self.collided | hit.any(-1)
        self.min_separation = torch.minimum(self.min_separation, pair_min.amin((-1, -2)))
        _, dist = self._goal_geometry()
        reached_before = self.reached
        self.reached = self.reached | (dist < cfg.goal_radius)

        turned = colregs.wrap_to_pi(psi1 - before["psi"])
        starboard = turned > math.radians(cfg.turn_threshold_deg)
        r_colregs = torch.where(
            before["give_way"], torch.where(starboard, cfg.r_colregs, -cfg.r_colregs), 0.0
        )
        r_goal = goal_reward(reached_before, self.reached, dist, cfg.r_goal, cfg.lambda_goal)
        per_ship = r_goal + r_colregs - cfg.r_collision * hit.to(self.dtype)
        self._update_labels()
        return per_ship

    def _terminated(self) -> torch.Tensor:
        return self.reached.all(-1) | (self.collided & self.cfg.end_on_collision)

    # ---- metrics ------------------------------------------------------------------------------
    def episode_metrics(self, rollout: TensorDictBase) -> dict[str, torch.Tensor]:
        """Per-episode tensors of each env's first episode in ``rollout [E, T]``."""
        end = first_episode_end(rollout)
        info = rollout.get(("next", "ships", "info"))
        collided = at_end(info.get("collided"), end)[:, 0]
        first_info = rollout.get(("ships", "info"))
        encounter = first_info.get("encounter")[:, 0]  # labels at the start, [E, n, n]
        valid = torch.arange(rollout.shape[1], device=end.device) <= end.unsqueeze(-1)
        comp = colregs.colregs_compliance(
            info.get("position"),
            info.get("heading"),
            encounter,
            first_info.get("role")[:, 0],
            valid=valid,
        )
        return {
            "steps": (end + 1).to(torch.float32),
            "final_distance": at_end(info.get("distance"), end),
            "path_length": path_length(rollout, end),
            "success": at_end(info.get("reached"), end).all(-1) & ~collided,
            "collision": collided,
            "min_separation": at_end(info.get("min_separation"), end)[:, 0],
            "give_way_obligated": comp.ship_obligated,  # [E, n]
            "give_way_compliant": comp.ship_compliant & comp.ship_obligated,
            "encounter": encounter[:, 0, 1] if encounter.shape[-1] == 2 else torch.zeros_like(end),
        }

    @staticmethod
    def summarize(per_episode: dict[str, torch.Tensor]) -> dict:
        """The evaluation JSON of :meth:`episode_metrics`' tensors."""
        success, encounter = per_episode["success"], per_episode["encounter"]
        n_obligated = int(per_episode["give_way_obligated"].sum())
        compliant = int(per_episode["give_way_compliant"].sum())
        return {
            **rate_summary(per_episode),
            "collision_rate": float(per_episode["collision"].float().mean()),
            "collision_ci95": rate(per_episode["collision"])["ci95"],
            "colregs_compliance_rate": compliant / n_obligated if n_obligated else None,
            "min_separation_mean": float(per_episode["min_separation"].mean()),
            "total_path_length_mean": float(per_episode["path_length"].sum(-1).mean()),
            "success_by_encounter": {
                name: rate(success[encounter == code])
                for code, name in ENCOUNTER_NAMES.items()
                if bool((encounter == code).any())
            },
        }
