"""Scenario "navigation": a speaker tells ships, by messages, which landmark to reach.

Groups: ``"speaker"`` [num_envs, 1] and ``"ships"`` [num_envs, n_ships].

- speaker observation: one-hot target colour of each ship, concatenated (N·M);
  speaker action: the message, k values in [-1, 1].
- ship observation (scaled to O(1)): u/U0, v/U0 (velocity in the ship frame), β/π, δ/δ_max,
  r·L/U0, then per landmark the relative bearing θ_i/π (+ to starboard) and distance d_i/D_max,
  then a one-hot ship index when N > 1; the received message is ``("ships", "message_in")``.
  ship action: [n_cmd, δ_cmd] in [-1, 1] (revolutions 0…n_max, rudder ±δ_max).
- reward, the same team value for every agent: Σ_ships of r_goal on the step a ship
  first comes within ``goal_radius`` of its target, λ_goal·distance while it has not, and 0 once
  it has arrived (a latched r_goal every step would pay a team for keeping one ship waiting just
  outside its goal while another collects; docs/scenarios.md).
- episode: terminated when every ship has reached its target, truncated after ``max_steps``.

Geometry (calibrated in docs/scenarios.md): ships start side by side at the origin
heading north (± ``heading_jitter_deg``) at ``start_speed``; landmarks lie in the forward sector
±``sector_deg``/2 at ``landmark_distance`` [min, max] from the start, at least
``min_separation`` apart (rejection sampling, batched).

``("ships", "info")`` carries what metrics and rendering need (policies must not read it):
position [m], heading [rad], distance to target [m], reached, wrong landmark reached first.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded

from marine_rl.config.scenario import NavigationConfig
from marine_rl.config.schema import validate
from marine_rl.dynamics.mmg import DELTA, PSI, R, X, Y
from marine_rl.envs.base import ShipEnvBase, angle_feature, goal_reward, group, message_spec
from marine_rl.envs.episodes import at_end, first_episode_end, path_length, rate_summary
from marine_rl.errors import ConfigError
from marine_rl.maritime.colregs import wrap_to_pi

_REJECTION_TRIES = 32
_REJECTION_ROUNDS = 64  # 2048 candidates per env (acceptance rate: docs/scenarios.md, Geometry)


class ShipNavigationEnv(ShipEnvBase):
    """Batched cooperative navigation with a speaker and ``n_ships`` ships (module docstring)."""

    def __init__(
        self,
        num_envs: int = 1,
        n_ships: int = 1,
        n_landmarks: int = 3,
        message_dim: int | None = None,
        *,
        binary_messages: bool = False,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
        seed: int | None = None,
        **options,
    ):
        cfg = NavigationConfig(
            n_ships=n_ships, n_landmarks=n_landmarks, message_dim=message_dim, **options
        )
        super().__init__(
            validate(cfg, "scenario."), num_envs=num_envs, device=device, dtype=dtype, seed=seed
        )
        self.n_landmarks = cfg.n_landmarks
        self.message_dim = cfg.k
        self.binary_messages = bool(binary_messages)
        self._distance_scale = cfg.landmark_distance_max
        B, n, M, k = self.num_envs, self.n_ships, self.n_landmarks, self.message_dim
        self.landmarks = self._zeros(B, M, 2)
        self.target = torch.zeros(B, n, dtype=torch.long, device=self.device)
        self.reached = torch.zeros(B, n, dtype=torch.bool, device=self.device)
        self.wrong_first = torch.zeros(B, n, dtype=torch.bool, device=self.device)
        self.message_in = self._zeros(B, n, k)
        self.group_sizes = {"speaker": 1, "ships": n}
        self._make_specs()

    # ---- specs --------------------------------------------------------------------------------
    def _observation_fields(self) -> list[tuple[str, int]]:
        fields = [("u", 1), ("v", 1), ("beta", 1), ("delta", 1), ("r", 1)]
        fields += [("bearing", self.n_landmarks), ("distance", self.n_landmarks)]
        return fields + ([("ship_index", self.n_ships)] if self.n_ships > 1 else [])

    def _make_specs(self) -> None:
        B, n, M, k = self.num_envs, self.n_ships, self.n_landmarks, self.message_dim
        dev, dt = self.device, self.dtype
        sp_shape, sh_shape = (B, 1), (B, n)
        info = Composite(
            position=Unbounded((B, n, 2), device=dev, dtype=dt),
            heading=Unbounded((B, n), device=dev, dtype=dt),
            velocity=Unbounded((B, n, 2), device=dev, dtype=dt),
            distance=Unbounded((B, n), device=dev, dtype=dt),
            rudder=Unbounded((B, n), device=dev, dtype=dt),
            reached=Categorical(2, (B, n), dtype=torch.bool, device=dev),
            wrong_landmark_first=Categorical(2, (B, n), dtype=torch.bool, device=dev),
            shape=sh_shape,
        )
        state_dim = M * n + n * self.ship_obs_dim
        self.observation_spec = Composite(
            speaker=group(
                sp_shape,
                observation=Binary(n=n * M, shape=(B, 1, n * M), device=dev, dtype=dt),
            ),
            ships=group(
                sh_shape,
                observation=Unbounded((B, n, self.ship_obs_dim), device=dev, dtype=dt),
                message_in=message_spec((B, n, k), self.binary_messages, dev, dt),
                info=info,
            ),
            state=Unbounded((B, state_dim), device=dev, dtype=dt),
            shape=(B,),
            device=dev,
        )
        self.action_spec = Composite(
            speaker=group(
                sp_shape, action=Bounded(-1.0, 1.0, shape=(B, 1, k), device=dev, dtype=dt)
            ),
            ships=group(sh_shape, action=self._physical_action_spec(n)),
            shape=(B,),
            device=dev,
        )
        self.reward_spec = self._reward_specs()
        self.done_spec = self._done_specs()

    # ---- episodes -----------------------------------------------------------------------------
    def _sample_landmarks(self) -> torch.Tensor:
        """Landmarks ``[B, M, 2]`` in the forward sector, pairwise ≥ ``min_separation`` apart.

        Batched rejection sampling, ``_REJECTION_TRIES`` candidates per env and round; envs with
        no valid candidate are drawn again (bounded rounds, then a ConfigError: infeasible).
        """
        cfg, M, T = self.cfg, self.n_landmarks, _REJECTION_TRIES
        half = math.radians(cfg.sector_deg) / 2
        lo, hi = cfg.landmark_distance_min, cfg.landmark_distance_max
        out = self._zeros(self.num_envs, M, 2)
        todo = torch.arange(self.num_envs, device=self.device)
        for _ in range(_REJECTION_ROUNDS):
            B = todo.numel()
            bearing = (self._rand(B, T, M) * 2 - 1) * half
            dist = torch.sqrt(lo**2 + (hi**2 - lo**2) * self._rand(B, T, M))  # uniform in area
            pts = torch.stack((dist * torch.cos(bearing), dist * torch.sin(bearing)), dim=-1)
            eye = torch.eye(M, device=self.device, dtype=self.dtype)
            gaps = torch.cdist(pts, pts) + eye * 1e9
            ok = gaps.flatten(-2).amin(-1) >= cfg.min_separation  # [B, T]
            good = ok.any(-1)
            first = ok.float().argmax(-1)
            out[todo[good]] = pts[good, first[good]]
            todo = todo[~good]
            if todo.numel() == 0:
                return out
        raise ConfigError(
            f"min_separation={cfg.min_separation!r}: no placement of {M} landmarks that far apart "
            f"found in the sector; lower it or widen sector_deg / landmark_distance_*"
        )

    def _start_episodes(self, mask: torch.Tensor) -> None:
        cfg, B, n = self.cfg, self.num_envs, self.n_ships
        self.landmarks = torch.where(mask.view(B, 1, 1), self._sample_landmarks(), self.landmarks)
        target = torch.randint(self.n_landmarks, (B, n), generator=self.rng, device=self.device)
        self.target = torch.where(mask.view(B, 1), target, self.target)
        offsets = (
            torch.arange(n, device=self.device, dtype=self.dtype) - (n - 1) / 2
        ) * cfg.ship_spacing
        position = torch.stack((torch.zeros_like(offsets), offsets), dim=-1).expand(B, n, 2)
        heading = (self._rand(B, n) * 2 - 1) * math.radians(cfg.heading_jitter_deg)
        speed = torch.full((B, n), cfg.start_speed, dtype=self.dtype, device=self.device)
        self._start_ships(mask, position, heading, speed)
        self.reached = self.reached & ~mask.view(B, 1)
        self.wrong_first = self.wrong_first & ~mask.view(B, 1)

    def _landmark_geometry(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Relative bearing [rad] and distance [m] of every landmark from every ship, [B, n, M]."""
        s = self.ship_state
        rel = self.landmarks.unsqueeze(1) - s[..., None, X : Y + 1]  # [B, n, M, 2]
        dist = torch.linalg.vector_norm(rel, dim=-1)
        bearing = wrap_to_pi(torch.atan2(rel[..., 1], rel[..., 0]) - s[..., PSI, None])
        return bearing, dist

    def _observe(self) -> dict:
        B, n, M = self.num_envs, self.n_ships, self.n_landmarks
        s = self.ship_state
        u, v, beta = self._speed_features()
        bearing, dist = self._landmark_geometry()
        ship_obs = self._pack(
            {
                "u": u,
                "v": v,
                "beta": angle_feature(beta),
                "delta": s[..., DELTA] / self.params.delta_max,
                "r": s[..., R] * self.params.L / self.cruise_speed,
                "bearing": angle_feature(bearing),
                "distance": dist / self._distance_scale,
                "ship_index": torch.eye(n, device=self.device, dtype=self.dtype).expand(B, n, n),
            }
        )
        speaker_obs = F.one_hot(self.target, M).to(self.dtype).reshape(B, 1, n * M)
        target_dist = dist.gather(-1, self.target.unsqueeze(-1)).squeeze(-1)
        return {
            "speaker": {"observation": speaker_obs},
            "ships": {
                "observation": ship_obs,
                "message_in": self.message_in,
                "info": {
                    "position": s[..., X : Y + 1],
                    "heading": s[..., PSI],
                    "velocity": self._velocity(),
                    "distance": target_dist,
                    "rudder": s[..., DELTA],
                    "reached": self.reached,
                    "wrong_landmark_first": self.wrong_first,
                },
            },
            "state": torch.cat((speaker_obs.reshape(B, -1), ship_obs.reshape(B, -1)), dim=-1),
        }

    def _deliver_messages(self, actions: dict[str, torch.Tensor]) -> None:
        sent = actions["speaker"].clamp(-1.0, 1.0).expand(self.num_envs, self.n_ships, -1)
        self.message_in = (sent > 0).to(self.dtype) if self.binary_messages else sent

    def _advance_episode(self, before: dict[str, torch.Tensor]) -> torch.Tensor:
        _, dist = self._landmark_geometry()
        within = dist < self.cfg.goal_radius  # [B, n, M]
        on_target = within.gather(-1, self.target.unsqueeze(-1)).squeeze(-1)
        wrong = within.any(-1) & ~on_target
        self.wrong_first = self.wrong_first | (wrong & ~self.reached)
        reached_before = self.reached
        self.reached = self.reached | on_target
        target_dist = dist.gather(-1, self.target.unsqueeze(-1)).squeeze(-1)
        return goal_reward(
            reached_before, self.reached, target_dist, self.cfg.r_goal, self.cfg.lambda_goal
        )

    def _terminated(self) -> torch.Tensor:
        return self.reached.all(-1)

    # ---- metrics ------------------------------------------------------------------------------
    def episode_metrics(self, rollout: TensorDictBase) -> dict[str, torch.Tensor]:
        """Per-episode tensors of each env's first episode in ``rollout [E, T]``."""
        end = first_episode_end(rollout)
        info = rollout.get(("next", "ships", "info"))
        return {
            "steps": (end + 1).to(torch.float32),
            "final_distance": at_end(info.get("distance"), end),
            "path_length": path_length(rollout, end),
            "success": at_end(info.get("reached"), end).all(-1),
            "wrong_landmark_first": at_end(info.get("wrong_landmark_first"), end).any(-1),
        }

    @staticmethod
    def summarize(per_episode: dict[str, torch.Tensor]) -> dict:
        """The evaluation JSON of :meth:`episode_metrics`' tensors."""
        return {
            **rate_summary(per_episode),
            "wrong_landmark_first_rate": float(per_episode["wrong_landmark_first"].float().mean()),
        }
