"""Schemas of the scenarios (``conf/scenario/<name>.yaml``), without torch.

Lengths in m, times in s, speeds in m/s, angles in degrees (the config edge; the envs work in
radians). Each default lives here once; the YAML files name the schema and add comments.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from marine_rl.config.schema import param
from marine_rl.errors import ConfigError, check_range


@dataclass
class ScenarioConfig:
    """What every scenario has: its registry name."""

    name: str


@dataclass
class ShipScenarioConfig(ScenarioConfig):
    """The fields shared by the ship scenarios (MMG ships, control steps, goal reward)."""

    n_ships: int
    control_dt: float  # s between actions
    max_steps: int  # control steps per episode
    ship: str = "usv7"  # profile name in conf/ship/ or a path to a YAML file
    physics_dt: float = param(1.5, 0.0, low_open=True)  # s: RK4 substep limit
    # torch.compile the step's kernels (marine_rl.accel): the first compile of a batch shape
    # takes ~30 s, later processes read it from the disk cache; evaluation envs run eagerly
    compile_kernels: bool = True
    goal_radius: float = param(10.0, 0.0, low_open=True)  # m
    r_goal: float = 10.0  # reward on arrival
    lambda_goal: float = param(-0.01, None, 0.0)  # reward per metre of distance to the goal

    def check(self, prefix: str = "scenario.") -> None:
        """The physics substep must fit in a control step."""
        check_range(
            f"{prefix}physics_dt", self.physics_dt, 0.0, self.control_dt, low_inclusive=False
        )

    def env_kwargs(self) -> dict:
        """The env constructor's keyword arguments (every field but ``name``)."""
        return {k: v for k, v in asdict(self).items() if k != "name"}


@dataclass
class NavigationConfig(ShipScenarioConfig):
    """Scenario "navigation": a speaker tells the ships which landmark is theirs."""

    name: str = "navigation"
    n_ships: int = param(1, 1)
    control_dt: float = param(3.0, 0.0, low_open=True)
    max_steps: int = param(25, 1)
    n_landmarks: int = param(3, 1)
    message_dim: int | None = param(None, 1)  # None: 2 for one ship, 2N otherwise
    start_speed: float = param(0.6, 0.0, 3.0)  # m/s
    heading_jitter_deg: float = param(10.0, 0.0, 180.0)
    sector_deg: float = param(120.0, 0.0, 360.0, low_open=True)  # landmarks ahead, ± half
    landmark_distance_min: float = param(30.0, 0.0)  # m from the start
    landmark_distance_max: float = param(50.0, 0.0)  # m from the start
    min_separation: float = param(25.0, 0.0)  # m between landmarks
    ship_spacing: float = param(15.0, 0.0)  # m between ships at the start

    def check(self, prefix: str = "scenario.") -> None:
        """Landmark distances must form an interval."""
        super().check(prefix)
        check_range(
            f"{prefix}landmark_distance_max",
            self.landmark_distance_max,
            self.landmark_distance_min,
            None,
            low_inclusive=False,
        )

    @property
    def k(self) -> int:
        """Message length."""
        if self.message_dim is not None:
            return int(self.message_dim)
        return 2 if self.n_ships == 1 else 2 * self.n_ships


@dataclass
class EncounterConfig:
    """Geometry of the collision encounter sampler (:mod:`marine_rl.maritime.encounters`)."""

    r1: float = param(45.0, 0.0, low_open=True)  # m: inner start circle around P
    r2: float = param(90.0, 0.0, low_open=True)  # m: outer start circle
    weight_head_on: float = param(1.0, 0.0)
    weight_crossing: float = param(1.0, 0.0)
    weight_overtaking: float = param(1.0, 0.0)
    speed: float | None = param(None, 0.0, low_open=True)  # m/s; None: the ship's cruise speed
    overtaken_speed_ratio_min: float = param(0.55, 0.0, 1.0)
    overtaken_speed_ratio_max: float = param(0.7, 0.0, 1.0, low_open=True, high_open=True)
    goal_distance: float = param(30.0, 0.0)  # m beyond P
    # m: the overtaking ship's goal this far beyond the overtaken one's; None: the paper's
    # geometry (the overtaken ship's goal ρ·goal_distance beyond P, 9-14 m short of the other)
    overtaking_goal_gap: float | None = param(None, 0.0)
    radius_jitter: float = param(4.0, 0.0)  # m: spread of R_b − R_a
    bow_crossing_prob: float = param(0.25, 0.0, 1.0)
    heading_jitter_deg: float = param(1.0, 0.0, 5.0)
    head_on_jitter_deg: float = param(3.0, 0.0, 5.0)
    crossing_course_min_deg: float = param(45.0, 10.0, 170.0)
    crossing_course_max_deg: float = param(135.0, 10.0, 170.0)
    overtaking_course_jitter_deg: float = param(10.0, 0.0, 20.0)
    # N > 2: start bearings around P evenly spread (± a third of 360°/N), or random with gaps of
    # at least ring_min_gap_deg (all ships still reach P together)
    ring_bearings: str = param("even", choices=("even", "random"))
    ring_min_gap_deg: float = param(15.0, 0.0, 60.0)

    def check(self, prefix: str = "scenario.") -> None:
        """Rules that tie the sampler's fields together."""
        check_range(f"{prefix}r2", self.r2, self.r1, None, low_inclusive=False)
        weights = ("weight_head_on", "weight_crossing", "weight_overtaking")
        if sum(getattr(self, name) for name in weights) <= 0.0:
            raise ConfigError(
                f"{prefix}{', '.join(weights)} are all 0: allowed >= 0 with at least one > 0"
            )
        check_range(f"{prefix}radius_jitter", self.radius_jitter, 0.0, self.r2 - self.r1)
        check_range(
            f"{prefix}crossing_course_max_deg",
            self.crossing_course_max_deg,
            self.crossing_course_min_deg,
            170.0,
        )
        if self.weight_overtaking > 0.0:  # the overtaken ship starts at ρ·R + jitter ≥ R1
            check_range(
                f"{prefix}overtaken_speed_ratio_min",
                self.overtaken_speed_ratio_min,
                (self.r1 + self.radius_jitter) / self.r2,
                self.overtaken_speed_ratio_max,
            )

    def encounter_config(self) -> EncounterConfig:
        """The sampler's part of this config."""
        names = {f.name for f in fields(EncounterConfig)}
        return EncounterConfig(**{k: v for k, v in asdict(self).items() if k in names})


@dataclass
class CollisionConfig(EncounterConfig, ShipScenarioConfig):
    """Scenario "collision": ships blind to each other talk to pass as COLREGs require."""

    name: str = "collision"
    n_ships: int = param(2, 2)
    control_dt: float = param(4.0, 0.0, low_open=True)
    max_steps: int = param(40, 1)
    message_dim: int = param(3, 1)
    cooperative: bool = True  # False: stand-on ships hold course and act only by messages
    r_colregs: float = param(0.2, 0.0)  # ± reward of a give-way ship's turn in the risk window
    turn_threshold_deg: float = param(1.0, 0.0, 90.0)  # heading change per step that counts
    r_collision: float = param(10.0, 0.0)
    collision_distance: float | None = param(None, 0.0, low_open=True)  # m; None: L
    end_on_collision: bool = True
    # the ship domain [ship lengths] of the safety metrics (and of r_safe, unless r_safe_distance)
    safe_distance: float = param(2.0, 0.0)
    # penalty per step on a ship inside r_safe_distance of another, × the depth (1 - d / d_r)
    r_safe: float = param(0.0, 0.0)
    # the domain of r_safe [ship lengths]; None: safe_distance (a wider one leaves a margin)
    r_safe_distance: float | None = param(None, 0.0, low_open=True)
    # observation frame: earth (the paper: heading and position in the earth frame) or ego
    # (everything relative to the own ship: unchanged by a rotation or translation of the scene)
    frame: str = param("earth", choices=("earth", "ego"))
    # AIS/radar-like sensing of the sensing_k nearest ships within sensing_range [m], beside the
    # messages (marine_rl.maritime.sensing); arpa: AIS plus each sensed ship's relative velocity,
    # DCPA and TCPA (a radar's ARPA plot); none: the paper's blind ships
    sensing: str = param("none", choices=("none", "ais", "arpa"))
    sensing_k: int = param(3, 1)
    sensing_range: float = param(200.0, 0.0, 10_000.0, low_open=True)
    sensing_position_noise: float = param(0.0, 0.0)  # m, standard deviation
    sensing_course_noise_deg: float = param(0.0, 0.0, 90.0)  # standard deviation
    sensing_dropout: float = param(0.0, 0.0, 1.0, high_open=True)  # P(a ship in range is missed)
    # explicit scenarios (marine_rl.maritime.scenario_file): a shipped name (conf/scenarios/) or
    # a YAML path; None: the sampler only
    file: str | None = None
    # share of the episodes drawn from the file, the rest from the sampler; 1: env b always
    # plays case b mod C (evaluation); below 1: a case drawn at random per episode
    file_fraction: float = param(1.0, 0.0, 1.0)
    # the roles of every ship but the first: file (as written), learned, hold (hold course and
    # stay silent)
    file_targets: str = param("file", choices=("file", "learned", "hold"))
    # the learned ships' start heading ± this (uniform) in the file's episodes (e.g. with
    # episodes_per_case > 1, how robust a pass is); None: the file's own heading_jitter_deg
    file_heading_jitter_deg: float | None = param(None, 0.0, 45.0)
    # a mix of fleet sizes: each episode has N ships, N drawn uniformly from this list (each in
    # [2, n_ships]; a size listed twice is drawn twice as often); the env's other ships are
    # absent (far away, silent, masked: the ("ships", "present") observation); None: always
    # n_ships
    fleet_sizes: list[int] | None = None
    # the env's sampler episodes: geometry (start radii, goal distances, every gap) scaled
    # about P by a factor drawn uniformly in [1, geometry_scale_max]; headings and speeds
    # kept. 1: the paper's distances (raise max_steps with it: trips grow by the same factor)
    geometry_scale_max: float = param(1.0, 1.0, 10.0)
    # the sampler's episodes: every ship but the first holds course and speed and stays silent
    # (a target that neither manoeuvres nor talks) with this probability; 0: all learned
    hold_prob: float = param(0.0, 0.0, 1.0)
    # what hold_prob draws: ship (each ship but the first on its own) or episode (all of them
    # together: the whole fleet learned, or the first ship alone among silent holding targets,
    # as Imazu's own-ship mode)
    hold_scope: str = param("ship", choices=("ship", "episode"))
    # the sampler's ring episodes (N > 2): every ship but the first is slow (speed and
    # revolutions x U[overtaken_speed_ratio_min, _max], starting that much nearer P so it still
    # arrives with the others, as Imazu's slow targets) with this probability; 0: all at speed
    ring_slow_prob: float = param(0.0, 0.0, 1.0)
    # the sampler's ring episodes (N > 2): with this probability ship 1 leaves its bearing and
    # sails ahead of the first ship on its course (± overtaking_course_jitter_deg), slow as
    # above and arriving at P with the rest (Imazu's "0s" targets: an overtaking inside a
    # multi-ship encounter); its goal and the first ship's as in the two-ship overtaking
    ring_overtaking_prob: float = param(0.0, 0.0, 1.0)
    # share of the sampler's episodes drawn plain, as if ring_bearings, geometry_scale_max,
    # hold_prob, ring_slow_prob and ring_overtaking_prob were at their defaults (even bearings,
    # the paper's distances, every ship learned and at speed); the rest get those options, so
    # one run trains on the default sampler and a widened one together. 0: every episode widened
    plain_prob: float = param(0.0, 0.0, 1.0)

    def check(self, prefix: str = "scenario.") -> None:
        ShipScenarioConfig.check(self, prefix)
        EncounterConfig.check(self, prefix)
        for size in self.fleet_sizes or []:
            check_range(f"{prefix}fleet_sizes", size, 2, self.n_ships)
        if self.ring_bearings == "random":  # n_ships minimum gaps must fit in the circle
            limit = 360.0 / self.n_ships
            check_range(
                f"{prefix}ring_min_gap_deg", self.ring_min_gap_deg, 0.0, limit, high_inclusive=False
            )
        sampler = self.file is None or self.file_fraction < 1.0
        for name in ("ring_slow_prob", "ring_overtaking_prob"):  # rings need 3+ ships
            if getattr(self, name) > 0.0 and self.n_ships <= 2 and sampler:
                raise ConfigError(
                    f"{prefix}{name}={getattr(self, name)} acts on rings of more than two "
                    f"ships: allowed with {prefix}n_ships >= 3 (now {self.n_ships})"
                )


@dataclass
class SpeakerListenerConfig(ScenarioConfig):
    """What the speaker–listener scenarios share (distances in MPE world units)."""

    max_cycles: int = param(25, 1)  # steps per episode
    # success: final listener-goal distance below listener size 0.075 + landmark size 0.04
    reach_distance: float = param(0.115, 0.0, low_open=True)
    # xy: the listener's force (x, y) in [-1, 1]^2; mpe: mpe2's 5 values [no-op, -x, +x, -y, +y]
    listener_action: str = param("xy", choices=("xy", "mpe"))


@dataclass
class MPESpeakerListenerConfig(SpeakerListenerConfig):
    """Scenario "mpe_speaker_listener": mpe2's simple_speaker_listener_v4."""

    name: str = "mpe_speaker_listener"
    # mpe2's Discrete(3) / Discrete(5) actions (continuous_actions=False), each the argmax of
    # the actor's 3 / 5 values (needs listener_action: mpe); false: its Box(0, 1) actions
    discrete_actions: bool = False
    # mpe2: mpe2's order (positions move with the previous step's velocity, PettingZoo #965,
    # so an action moves the listener one step later); openai: openai/multiagent-particle-envs'
    # order, the MADDPG paper's env (the new velocity moves it in the same step), as VMAS does
    integrator: str = param("mpe2", choices=("mpe2", "openai"))

    def check(self, prefix: str = "scenario.") -> None:
        """The discrete interface has the listener's 5 values, not (x, y)."""
        if self.discrete_actions and self.listener_action != "mpe":
            raise ConfigError(
                f"{prefix}listener_action={self.listener_action!r} with "
                f"{prefix}discrete_actions=true: allowed mpe (mpe2's 5 discrete moves)"
            )


@dataclass
class VmasSpeakerListenerConfig(SpeakerListenerConfig):
    """Scenario "vmas_speaker_listener": the same task on VMAS's batched simulator
    (:mod:`marine_rl.envs.libs.vmas`), continuous actions."""

    name: str = "vmas_speaker_listener"
