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
- ``frame="ego"``: instead of sin ψ, cos ψ and the position relative to P in the earth frame,
  the observation carries P in the ship's body frame (x forward, y to starboard) / R2, so that
  a rotated or translated scene gives the same observations.
- ``sensing="ais"``: the observation ends with the ``sensing_k`` nearest ships within
  ``sensing_range`` (:mod:`marine_rl.maritime.sensing`), beside the messages; ``"arpa"``: the
  same with each sensed ship's relative velocity, DCPA and TCPA added.
- ``file``: episodes from a scenario file (:mod:`marine_rl.maritime.scenario_file`) instead of
  (or, with ``file_fraction`` < 1, beside) the sampler. Its scripted ships (roles ``hold`` and
  ``pid``) ignore the policy's physical actions; silent ships' messages are not delivered; the
  collision checks, the reward and the episode end count only pairs with a learned ship.
- ``r_safe``: each learned ship inside ``r_safe_distance`` (ship lengths; default
  ``safe_distance``, the metrics' domain) of another pays ``r_safe·(1 − d/d_r)`` per step (0 by
  default, the paper's reward).

``("ships", "info")`` carries what metrics and rendering need (policies must not read it).
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded

from marine_rl.accel import compiled
from marine_rl.config.algo import PIDConfig
from marine_rl.config.scenario import CollisionConfig
from marine_rl.config.schema import validate
from marine_rl.envs.base import (
    FUSED_STEP_MAX_SHIPS,
    ShipEnvBase,
    group,
    message_spec,
)
from marine_rl.envs.collision_step import (
    EPISODE_FIELDS,
    Constants,
    fused_step,
    hold,
    restart,
    transition,
)
from marine_rl.envs.episodes import at_end, first_episode_end, path_length, rate, rate_summary
from marine_rl.maritime import colregs
from marine_rl.maritime.encounters import fleet_uniforms, mixed_fleet_uniforms
from marine_rl.maritime.scenario_file import case_tensors, load_scenario_file
from marine_rl.maritime.sensing import Sensing, sensing_draws

#: Encounter code -> name in the evaluation JSON.
ENCOUNTER_NAMES = {
    int(colregs.Encounter.HEAD_ON): "head_on",
    int(colregs.Encounter.CROSSING): "crossing",
    int(colregs.Encounter.OVERTAKING): "overtaking",
}


def closest_approach_summary(closest_L: torch.Tensor) -> dict:
    """The distribution of per-episode closest approaches ``[E]`` [ship lengths]: quantiles and
    the shares below 1, 2 and 3 L."""
    q = torch.tensor([0.05, 0.25, 0.5, 0.75], dtype=closest_L.dtype, device=closest_L.device)
    values = torch.quantile(closest_L, q).tolist()
    out = {f"p{int(100 * p)}": v for p, v in zip(q.tolist(), values, strict=True)}
    out["median"] = out.pop("p50")
    for limit in (1, 2, 3):
        out[f"below_{limit}L"] = int((closest_L < limit).sum()) / max(closest_L.numel(), 1)
    return {**out, "episodes": int(closest_L.numel())}


class ShipCollisionEnv(ShipEnvBase):
    """Batched cooperative collision avoidance of ``n_ships`` ships (module docstring)."""

    episode_fields = EPISODE_FIELDS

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
        self.sensing = None
        if cfg.sensing != "none":
            self.sensing = Sensing(
                cpa=cfg.sensing == "arpa",
                k=cfg.sensing_k,
                range=cfg.sensing_range,
                position_noise=cfg.sensing_position_noise,
                course_noise=math.radians(cfg.sensing_course_noise_deg),
                dropout=cfg.sensing_dropout,
            )
        self.case_names: list[str] = []
        self._file = None
        if cfg.file is not None:
            scenario = load_scenario_file(cfg.file).with_targets(cfg.file_targets)
            self.case_names, cases = case_tensors(
                scenario, n_ships, self.params.L, self.encounter_cfg.speed, self.device, dtype
            )
            jitter = scenario.heading_jitter_deg
            if cfg.file_heading_jitter_deg is not None:
                jitter = cfg.file_heading_jitter_deg
            jitter = math.radians(jitter)
            self._file = (cases, float(cfg.file_fraction), jitter)
            if scenario.max_steps is not None:  # the episode length the file's cases need
                self.max_steps = scenario.max_steps
        pid = PIDConfig()
        self.constants = Constants(
            delta_max=self.params.delta_max,
            L=self.params.L,
            cruise_speed=self.cruise_speed,
            n_cruise=self.n_cruise,
            scale=self.encounter_cfg.r2,
            goal_radius=cfg.goal_radius,
            turn_threshold=math.radians(cfg.turn_threshold_deg),
            r_colregs=cfg.r_colregs,
            r_goal=cfg.r_goal,
            lambda_goal=cfg.lambda_goal,
            r_collision=cfg.r_collision,
            collision_distance=self.collision_distance,
            end_on_collision=cfg.end_on_collision,
            max_steps=self.max_steps,
            binary_messages=self.binary_messages,
            cooperative=cfg.cooperative,
            ego=cfg.frame == "ego",
            sensing=self.sensing,
            r_safe_distance=(cfg.r_safe_distance or cfg.safe_distance) * self.params.L,
            r_safe=cfg.r_safe,
            scripted=self._file is not None or cfg.fleet_sizes is not None or cfg.hold_prob > 0,
            fleet_sizes=None if cfg.fleet_sizes is None else tuple(cfg.fleet_sizes),
            geometry_scale_max=cfg.geometry_scale_max,
            hold_prob=cfg.hold_prob,
            hold_episode=cfg.hold_scope == "episode",
            ring_slow_prob=cfg.ring_slow_prob,
            ring_overtaking_prob=cfg.ring_overtaking_prob,
            plain_prob=cfg.plain_prob,
            pid_kp=pid.kp,
            pid_kd=pid.kd,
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
        self.scripted = torch.zeros(B, n, **long)  # ROLES code: 0 learned, 1 hold, 2 pid
        self.talks = torch.ones(B, n, dtype=torch.bool, device=self.device)
        self.meeting_point = self._zeros(B, 2)  # P [m]
        self.case = torch.full((B,), -1, **long)  # the file's case index; -1: the sampler
        # others[i] = indices of the ships whose messages ship i hears, in index order
        idx = torch.arange(n, device=self.device)
        self._others = torch.stack([torch.cat((idx[:i], idx[i + 1 :])) for i in range(n)])
        self.fused_step = B * n <= FUSED_STEP_MAX_SHIPS
        self._step_fn = compiled(transition) if self.compile_kernels else transition
        self._fused_fn = (
            compiled(fused_step, cpp_wrapper=True) if self.compile_kernels else fused_step
        )
        self._restart_fn = compiled(restart) if self.compile_kernels else restart
        self.group_sizes = {"ships": n}
        self._make_specs()

    # ---- specs --------------------------------------------------------------------------------
    def _observation_fields(self) -> list[tuple[str, int]]:
        frame = (
            ("p_forward", "p_starboard") if self.constants.ego else ("sin_psi", "cos_psi", "x", "y")
        )
        names = ("delta", "beta", *frame, "goal_distance", "goal_bearing", "u", "v", "r")
        fields = [(name, 1) for name in names]
        if self.sensing is not None:
            fields.append(("sensed", self.sensing.k * self.sensing.features))
        return fields

    def _sensing_draws(self) -> torch.Tensor | None:
        """The noisy sensor's random numbers for one observation (None: exact sensing)."""
        if self.sensing is None or not self.sensing.noisy:
            return None
        shape = (self.num_envs, self.n_ships, self.n_ships)
        return sensing_draws(shape, self.rng, self.device, self.dtype)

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
            yaw_rate=Unbounded(sh, device=dev, dtype=dt),
            min_separation=Unbounded(sh, device=dev, dtype=dt),
            collided=flag.clone(),
            learned=flag.clone(),
            case=Unbounded(sh, dtype=torch.long, device=dev),
            shape=sh,
        )
        present = {} if self.constants.fleet_sizes is None else {"present": flag.clone()}
        self.observation_spec = Composite(
            ships=group(
                sh,
                observation=Unbounded((B, n, self.ship_obs_dim), device=dev, dtype=dt),
                message_in=message_spec((B, n, (n - 1) * k), self.binary_messages, dev, dt),
                info=info,
                **present,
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

    # ---- the step, as pure functions over the episode state -------------------------------------
    def _outputs(self, flat: dict[str, torch.Tensor]) -> dict:
        """Nest the step functions' flat outputs as the TensorDict entries."""
        ships = {"observation": flat.pop("observation"), "message_in": flat.pop("message_in")}
        if "present" in flat:  # scenario.fleet_sizes
            ships["present"] = flat.pop("present")
        if "reward" in flat:
            ships["reward"] = flat.pop("reward")
        root = {key: flat.pop(key) for key in ("state", "done", "terminated", "truncated")}
        return {"ships": {**ships, "info": flat}, **root}

    def _restart(self, mask: torch.Tensor) -> dict:
        n = self.n_ships
        sampler = (
            fleet_uniforms(n) if self.constants.fleet_sizes is None else mixed_fleet_uniforms(n)
        )
        slow = n if self.constants.ring_slow_prob > 0.0 else 0  # one per ship for its speed
        overtaken = 3 if self.constants.ring_overtaking_prob > 0.0 else 0  # draw, ρ, course
        scaled = self.constants.geometry_scale_max > 1.0  # one uniform for the scale
        roles = n if self.constants.hold_prob > 0.0 else 0  # one per ship for its role
        plain = int(self.constants.plain_prob > 0.0)  # one for plain or widened
        draws = plain + sampler + slow + overtaken + int(scaled) + roles
        draws += 0 if self._file is None else 2 + n
        uniforms = self._rand(draws, self.num_envs)
        fields, ep, out = self._restart_fn(
            self.constants,
            self.encounter_cfg,
            self.encounter_cfg.speed,
            uniforms,
            mask,
            self.ship_fields,
            self._episode(),
            self._file,
            self._sensing_draws(),
        )
        self._set_episode(ep, fields)
        return self._outputs(out)

    def _before_physics(self) -> dict[str, torch.Tensor]:
        return {"fields": self.ship_fields}

    def _transition(
        self, before: dict[str, torch.Tensor], actions: dict[str, torch.Tensor]
    ) -> dict:
        ep, out = self._step_fn(
            self.constants,
            before["fields"],
            self.ship_fields,
            self._episode(),
            actions["ships"][..., 2:],
            self._others,
            self._sensing_draws(),
        )
        self._set_episode(ep)
        return self._outputs(out)

    def _hold_commands(
        self, delta_cmd: torch.Tensor, n_cmd: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return hold(self.constants, self.ship_fields, self._episode(), delta_cmd, n_cmd)

    def _fused_step(self, actions: dict[str, torch.Tensor]) -> dict:
        action = actions["ships"]
        fields, ep, out, finite = self._fused_fn(
            self.constants,
            self.physics,
            self.ship_fields,
            self._episode(),
            action,
            self._others,
            self._sensing_draws(),
        )
        self._check_finite({"ships": action}, finite)
        self._set_episode(ep, fields)
        return self._outputs(out)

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
        learned = first_info.get("learned")[:, 0]  # [E, n]
        closest = at_end(info.get("min_separation"), end)[:, 0]
        start = first_info.get("position")[:, 0]
        return {
            "steps": (end + 1).to(torch.float32),
            "final_distance": at_end(info.get("distance"), end),
            "path_length": path_length(rollout, end),
            "success": at_end(info.get("reached"), end).all(-1) & ~collided,
            "collision": collided,
            "min_separation": closest,
            "closest_approach_L": closest / self.params.L,
            "inside_safe_distance": closest < self.cfg.safe_distance * self.params.L,
            "give_way_obligated": comp.ship_obligated & learned,  # [E, n]
            "give_way_compliant": comp.ship_compliant & comp.ship_obligated & learned,
            "encounter": encounter[:, 0, 1] if encounter.shape[-1] == 2 else torch.zeros_like(end),
            "learned": learned,
            "straight_distance": torch.linalg.vector_norm(
                first_info.get("goal")[:, 0] - start, dim=-1
            ),
            "case": first_info.get("case")[:, 0, 0],
        }

    @staticmethod
    def summarize(per_episode: dict[str, torch.Tensor]) -> dict:
        """The evaluation JSON of :meth:`episode_metrics`' tensors."""
        success, encounter = per_episode["success"], per_episode["encounter"]
        n_obligated = int(per_episode["give_way_obligated"].sum())
        compliant = int(per_episode["give_way_compliant"].sum())
        closest = per_episode["closest_approach_L"]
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
            "inside_safe_distance_rate": rate(per_episode["inside_safe_distance"])["rate"],
            "closest_approach_L": closest_approach_summary(closest),
            "closest_approach_by_encounter_L": {
                name: closest_approach_summary(closest[encounter == code])
                for code, name in ENCOUNTER_NAMES.items()
                if bool((encounter == code).any())
            },
        }
