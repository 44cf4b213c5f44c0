"""Explicit scenarios (scenario files, Imazu), scripted and silent ships, the ego frame, AIS
sensing and the safe-distance reward and metrics of the collision scenario."""

import math

import pytest
import torch
import yaml

from marine_rl.envs.collision import ShipCollisionEnv, closest_approach_summary
from marine_rl.errors import ConfigError
from marine_rl.maritime.colregs import heading_vector, pairwise_cpa
from marine_rl.maritime.scenario_file import (
    case_tensors,
    load_scenario_file,
    parse_scenario_file,
)
from marine_rl.maritime.sensing import CPA_FEATURES, SENSED_FEATURES

ACTION = ("ships", "action")
INFO = ("ships", "info")
OBS = ("ships", "observation")
L = 7.0  # usv7


def write(tmp_path, cases, **top) -> str:
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"name": "test", "units": "metres", **top, "cases": cases}))
    return str(path)


def ship(x, y, heading, goal, **extra):
    return {"position": [x, y], "heading_deg": heading, "goal": goal, **extra}


def constant_actions(env, value: torch.Tensor):
    def policy(td):
        return td.set(ACTION, value.expand(env.full_action_spec[ACTION].shape).clone())

    return policy


# ---- the file format -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("case", "message"),
    [
        ({"ships": [ship(0, 0, 0, [1, 0], role="boat"), ship(50, 0, 180, [0, 0])]}, ".role='boat'"),
        ({"ships": [{"position": [0, 0], "heading_deg": 0}, ship(9, 0, 0, [1, 0])]}, ".goal"),
        ({"ships": [ship(0, 0, 0, [1, 0], speed=-1), ship(9, 0, 0, [1, 0])]}, ".speed=-1"),
        (
            {"ships": [ship(0, 0, 0, [1, 0], role="hold"), ship(9, 0, 0, [1, 0], role="pid")]},
            "learned",
        ),
        ({"ships": [ship(0, 0, 0, [1]), ship(9, 0, 0, [1, 0])]}, ".goal=[1]"),
        ({"ships": [ship(0, 0, 0, [1, 0])]}, "at least 2"),
        ({"ships": [ship(0, 0, 0, [1, 0], colour=1), ship(9, 0, 0, [1, 0])]}, "colour"),
    ],
)
def test_bad_files_name_the_field(case, message):
    with pytest.raises(ConfigError, match="cases\\[0\\]") as err:
        parse_scenario_file({"cases": [case]})
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_unknown_file_names_the_shipped_ones():
    with pytest.raises(ConfigError, match="imazu"):
        ShipCollisionEnv(2, file="no_such_scenario")


def test_imazu_cases_follow_the_convention():
    """22 cases of 1-3 targets; the own ship heads north; every ship sailing straight at its
    speed reaches P at the same moment; slow targets sail at 0.7."""
    scenario = load_scenario_file("imazu")
    assert len(scenario.cases) == 22 and scenario.sizes() == [2, 3, 4]
    assert [len(c.ships) - 1 for c in scenario.cases].count(1) == 4
    for n in scenario.sizes():
        _, t = case_tensors(scenario, n, L, 1.0)
        own = t["position"][:, 0]
        assert torch.allclose(own, torch.tensor([-20 * L, 0.0]).expand_as(own))
        assert torch.all(t["heading"][:, 0] == 0)
        arrival = 20 * L / 1.0  # s, the own ship's time to P at speed 1
        at_p = t["position"] + (t["speed"] * arrival).unsqueeze(-1) * heading_vector(t["heading"])
        assert torch.allclose(at_p, torch.zeros_like(at_p), atol=0.01)  # m: 3 decimals of L
        assert {round(v, 6) for v in t["rev_fraction"].flatten().tolist()} <= {1.0, 0.7}
        # every pair starts outside the 2 L safe passing distance
        gaps = torch.linalg.vector_norm(
            t["position"].unsqueeze(-3) - t["position"].unsqueeze(-2), dim=-1
        )
        gaps = gaps + torch.eye(n) * 1e9
        assert float(gaps.min()) > 3 * L
    assert ShipCollisionEnv(2, file="imazu").max_steps == 60  # the file's episode length
    compressed = load_scenario_file("imazu_10L")  # the same cases at half the distances
    assert [c.name for c in compressed.cases] == [c.name for c in scenario.cases]
    _, small = case_tensors(compressed, 4, L, 1.0)
    assert torch.allclose(small["position"] * 2, t["position"], atol=0.01)


# ---- scripted and silent ships -------------------------------------------------------------------
def test_env_plays_the_cases_in_order():
    env = ShipCollisionEnv(8, n_ships=2, file="imazu", seed=0)
    _, t = case_tensors(load_scenario_file("imazu"), 2, L, env.cruise_speed)
    td = env.reset()
    assert env.case_names == ["1", "2", "3", "4"]
    assert td[INFO]["case"][:, 0].tolist() == [0, 1, 2, 3, 0, 1, 2, 3]
    assert torch.allclose(td[INFO]["position"], t["position"].repeat(2, 1, 1))
    assert torch.allclose(td[INFO]["goal"], t["goal"].repeat(2, 1, 1))


def test_file_heading_jitter_turns_the_learned_ships_only():
    """``scenario.file_heading_jitter_deg`` overrides the file's jitter (imazu: 0): learned
    ships start within ±5° of the case's heading, uniform (the std of 400 draws within 4
    standard errors of 5°/√3), and holding targets exactly on it."""
    _, t = case_tensors(load_scenario_file("imazu"), 2, L, ShipCollisionEnv(1).cruise_speed)
    exact = ShipCollisionEnv(400, n_ships=2, file="imazu", seed=0).reset()[INFO]["heading"]
    assert torch.allclose(exact, t["heading"].repeat(100, 1))
    for targets in ("learned", "hold"):
        env = ShipCollisionEnv(
            400, n_ships=2, file="imazu", file_targets=targets, file_heading_jitter_deg=5.0, seed=0
        )
        turn = torch.rad2deg(env.reset()[INFO]["heading"] - t["heading"].repeat(100, 1))
        own = turn[:, 0]
        assert float(own.abs().max()) <= 5.0 + 1e-4 and float(own.abs().max()) > 4.5
        sd = 5.0 / math.sqrt(3)  # a uniform in [-5, 5], kurtosis 1.8:
        assert abs(float(own.std()) - sd) < 4 * sd * math.sqrt((1.8 - 1) / (4 * 400))
        if targets == "hold":
            assert bool((turn[:, 1].abs() < 1e-4).all())
        else:
            assert float(turn[:, 1].abs().max()) > 4.5


def test_hold_ship_ignores_actions_and_keeps_course(tmp_path):
    file = write(
        tmp_path, [{"ships": [ship(-60, 0, 0, [40, 0]), ship(0, 60, 180, [0, 0], role="hold")]}]
    )
    tracks = []
    for value in (torch.tensor([1.0, 1.0, 0, 0, 0]), torch.tensor([-1.0, -1.0, 0, 0, 0])):
        env = ShipCollisionEnv(1, n_ships=2, file=file, seed=0)
        rollout = env.rollout(30, constant_actions(env, value))
        tracks.append(rollout["next", *INFO, "position"][0, :, 1])
        heading = rollout["next", *INFO, "heading"][0, :, 1]
        assert torch.allclose(torch.sin(heading), torch.zeros_like(heading), atol=1e-6)
        assert bool((torch.cos(heading) < 0).all())  # south, as it started
        speed = torch.linalg.vector_norm(rollout["next", *INFO, "velocity"][0, :, 1], dim=-1)
        assert torch.allclose(speed, torch.full_like(speed, env.cruise_speed), rtol=0.02)
    assert torch.equal(tracks[0], tracks[1])


def test_pid_ship_reaches_its_goal(tmp_path):
    """A PID target starting at right angles to its goal's bearing turns and passes within the
    goal radius (10 m); the learned ship, far away, idles."""
    cases = [{"ships": [ship(-300, 0, 0, [-100, 0]), ship(0, 0, 90, [40, -60], role="pid")]}]
    env = ShipCollisionEnv(1, n_ships=2, file=write(tmp_path, cases), seed=0, max_steps=60)
    rollout = env.rollout(60, constant_actions(env, torch.tensor([-1.0, 0, 0, 0, 0])))
    track = rollout["next", *INFO, "position"][0, :, 1]
    miss = torch.linalg.vector_norm(track - torch.tensor([40.0, -60.0]), dim=-1)
    assert float(miss.min()) < 10.0


def test_silent_ships_are_not_heard(tmp_path):
    cases = [{"ships": [ship(-60, 0, 0, [40, 0]), ship(60, 30, 180, [0, 0], talks=False)]}]
    env = ShipCollisionEnv(1, n_ships=2, file=write(tmp_path, cases), seed=0)
    td = env.rollout(3, constant_actions(env, torch.tensor([0.5, 0, 0.3, -0.4, 0.9])))
    heard = td["next", "ships", "message_in"][0, -1]
    assert torch.allclose(heard[1], torch.tensor([0.3, -0.4, 0.9]))  # ship 1 hears ship 0
    assert torch.equal(heard[0], torch.zeros(3))  # ship 0 hears nothing from the silent ship


def test_scripted_pairs_do_not_count(tmp_path):
    """Two holding targets on a head-on collision course far from the learned ship: no
    collision, the episode ends when the learned ship arrives."""
    cases = [
        {
            "ships": [
                ship(0, -200, 0, [200, -200]),
                ship(-60, 100, 0, [0, 0], role="hold"),
                ship(60, 100, 180, [0, 0], role="hold"),
            ]
        }
    ]
    env = ShipCollisionEnv(1, n_ships=3, file=write(tmp_path, cases), seed=0, max_steps=60)
    rollout = env.rollout(60, constant_actions(env, torch.tensor([1.0, 0, 0, 0, 0])))
    info = rollout["next", *INFO]
    gap = torch.linalg.vector_norm(info["position"][0, :, 1] - info["position"][0, :, 2], dim=-1)
    assert float(gap.min()) < L  # the targets did pass through each other
    assert not bool(info["collided"].any())
    assert bool(rollout["next", "terminated"][0, -1]) and bool(info["reached"][0, -1, 0])
    assert float(info["min_separation"][0, -1, 0]) > 100.0  # pairs with the learned ship only


def test_file_fraction_mixes_with_the_sampler():
    env = ShipCollisionEnv(4000, n_ships=2, file="imazu", file_fraction=0.3, seed=1)
    case = env.reset()[INFO]["case"][:, 0]
    share = float((case >= 0).float().mean())
    assert abs(share - 0.3) < 4 * math.sqrt(0.3 * 0.7 / 4000)  # 4 sigma of a binomial share
    assert set(case[case >= 0].tolist()) == {0, 1, 2, 3}


@pytest.mark.parametrize("kwargs", [{"n_ships": 3}, {"n_ships": 4, "fleet_sizes": [2, 4]}])
def test_hold_prob_makes_sampler_targets_hold_and_stay_silent(kwargs):
    """scenario.hold_prob: each present ship but the first holds course and speed and is
    silent with that probability (a binomial share within 4 sigma); the first is always
    learned and absent ships stay absent."""
    p, B = 0.3, 2000
    env = ShipCollisionEnv(B, seed=2, hold_prob=p, **kwargs)
    td = env.reset()
    present = env.scripted[:, 1:] != 3
    hold = env.scripted[:, 1:] == 1
    assert bool(env.scripted[:, 0].eq(0).all())
    n = int(present.sum())
    share = float(hold.sum()) / n
    assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / n)
    assert torch.equal(env.talks[:, 1:], present & ~hold)
    policy = constant_actions(env, torch.tensor([1.0, 1.0, 0.5, 0.5, 0.5]))
    rollout = env.rollout(5, policy, auto_reset=False, tensordict=td)
    heading = rollout["next", *INFO, "heading"]
    held = hold[:, None, :].expand(-1, heading.shape[1], -1)
    turn = (heading[:, -1:, 1:] - heading[:, :1, 1:]).abs().expand_as(held)
    assert float(turn[held].max()) < 1e-5  # holding ships keep their heading under hard rudder
    assert float(turn[~held & present[:, None, :].expand_as(held)].max()) > 0.01


def test_hold_scope_episode_makes_all_targets_hold_together():
    """scenario.hold_scope=episode: one draw per episode, so every present ship but the first
    holds or none does, in a share of the episodes within 4 sigma of hold_prob."""
    p, B = 0.3, 2000
    env = ShipCollisionEnv(
        B, seed=2, n_ships=4, fleet_sizes=[2, 4], hold_prob=p, hold_scope="episode"
    )
    env.reset()
    present = env.scripted[:, 1:] != 3
    hold = env.scripted[:, 1:] == 1
    all_hold, none_hold = (hold | ~present).all(-1), ~hold.any(-1)
    assert bool((all_hold | none_hold).all()) and bool(env.scripted[:, 0].eq(0).all())
    share = float(all_hold.float().mean())
    assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / B)
    assert torch.equal(env.talks[:, 1:], present & ~hold)


def test_targets_hold_mode_makes_targets_scripted_and_silent():
    env = ShipCollisionEnv(4, n_ships=2, file="imazu", file_targets="hold", seed=0)
    env.reset()
    assert env.scripted[:, 1].tolist() == [1, 1, 1, 1] and env.scripted[:, 0].eq(0).all()
    assert not bool(env.talks[:, 1].any())


# ---- the ego frame -------------------------------------------------------------------------------
def _rotated(cases_ships, angle_deg: float, shift: tuple[float, float]) -> dict:
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)

    def move(p):
        return [c * p[0] - s * p[1] + shift[0], s * p[0] + c * p[1] + shift[1]]

    ships = [
        {
            **sh,
            "position": move(sh["position"]),
            "goal": move(sh["goal"]),
            "heading_deg": sh["heading_deg"] + angle_deg,
        }
        for sh in cases_ships
    ]
    return {"ships": ships, "meeting_point": move([0.0, 0.0])}


@pytest.mark.parametrize("sensing", ["none", "ais", "arpa"])
def test_ego_observations_do_not_change_when_the_scene_turns(tmp_path, sensing):
    """The same crossing, rotated by 0°, 90°, 137° and 225° and moved: identical observations
    (and so actions) over 20 steps of the same actions."""
    base = [ship(-60, 0, 0, [30, 0]), ship(-10, 55, -80, [5, -30])]
    cases = [_rotated(base, a, (d, -d)) for a, d in ((0, 0), (90, 100), (137, -40), (225, 7))]
    env = ShipCollisionEnv(
        4,
        n_ships=2,
        file=write(tmp_path, cases),
        frame="ego",
        sensing=sensing,
        seed=0,
        dtype=torch.float64,
    )
    g = torch.Generator().manual_seed(0)
    td = env.reset()
    for _ in range(20):
        obs = td[OBS]
        assert torch.allclose(obs, obs[:1].expand_as(obs), atol=1e-6)
        action = (2 * torch.rand(1, 2, 5, generator=g, dtype=torch.float64) - 1).expand(4, 2, 5)
        td = env.step(td.set(ACTION, action.clone()))["next"]
    # the earth frame does change
    earth = ShipCollisionEnv(4, n_ships=2, file=write(tmp_path, cases), seed=0).reset()[OBS]
    assert not torch.allclose(earth, earth[:1].expand_as(earth), atol=1e-3)


def test_sampler_observation_has_the_meeting_point_in_the_body_frame():
    env = ShipCollisionEnv(16, n_ships=2, frame="ego", seed=0)
    td = env.reset()
    layout = env.observation_layout
    assert list(layout)[2:4] == ["p_forward", "p_starboard"] and env.ship_obs_dim == 9
    obs, pos = td[OBS], td[INFO]["position"]
    psi = td[INFO]["heading"]
    dist = torch.linalg.vector_norm(pos, dim=-1) / env.encounter_cfg.r2
    forward = obs[..., layout["p_forward"]].squeeze(-1)
    starboard = obs[..., layout["p_starboard"]].squeeze(-1)
    assert torch.allclose(torch.hypot(forward, starboard), dist, atol=1e-5)
    to_p = torch.atan2(-pos[..., 1], -pos[..., 0]) - psi  # sampler ships head for P (±1°)
    assert torch.allclose(
        torch.atan2(starboard, forward), torch.atan2(torch.sin(to_p), torch.cos(to_p)), atol=0.03
    )


# ---- sensing -------------------------------------------------------------------------------------
def test_ais_sees_the_nearest_ships_in_the_body_frame(tmp_path):
    cases = [
        {
            "ships": [
                ship(0, 0, 0, [50, 0]),
                ship(0, 70, -90, [0, 0]),  # 70 m to starboard, heading west
                ship(-30, 0, 0, [50, 0], speed=0.5),  # 30 m astern
                ship(300, 0, 0, [350, 0]),  # out of range
            ]
        }
    ]
    env = ShipCollisionEnv(
        1,
        n_ships=4,
        file=write(tmp_path, cases),
        sensing="ais",
        sensing_k=4,
        sensing_range=200.0,
        seed=0,
    )
    td = env.reset()
    sensed = td[OBS][0, 0, env.observation_layout["sensed"]].reshape(4, SENSED_FEATURES)
    r2 = env.encounter_cfg.r2
    expected = torch.tensor(
        [
            [-30 / r2, 0.0, 0.0, 1.0, 0.5, 1.0],
            [0.0, 70 / r2, -1.0, 0.0, 1.0, 1.0],
            [0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0],
        ]
    )
    assert torch.allclose(sensed, expected, atol=1e-5)


def test_arpa_adds_relative_velocity_dcpa_and_tcpa(tmp_path):
    """The AIS scene above through ARPA: a crossing ship 70 m to starboard heading west at the
    own speed U closes at (−U, −U), reaches CPA after 35 m / U at 35√2 m; the slow ship astern
    is opening (TCPA 0, DCPA its distance now)."""
    cases = [
        {
            "ships": [
                ship(0, 0, 0, [50, 0]),
                ship(0, 70, -90, [0, 0]),
                ship(-30, 0, 0, [50, 0], speed=0.5),
            ]
        }
    ]
    options = {"n_ships": 3, "file": write(tmp_path, cases), "sensing_k": 2, "seed": 0}
    ais = ShipCollisionEnv(1, sensing="ais", **options)
    arpa = ShipCollisionEnv(1, sensing="arpa", **options)
    width = SENSED_FEATURES + CPA_FEATURES
    sensed = arpa.reset()[OBS][0, 0, arpa.observation_layout["sensed"]].reshape(2, width)
    seen_by_ais = ais.reset()[OBS][0, 0, ais.observation_layout["sensed"]].reshape(2, -1)
    assert torch.equal(sensed[:, :5], seen_by_ais[:, :5])  # AIS's values first, presence last
    assert torch.equal(sensed[:, -1], seen_by_ais[:, -1])
    r2, U, horizon = arpa.encounter_cfg.r2, arpa.encounter_cfg.speed, arpa.sensing.tcpa_horizon
    astern = [-0.5, 0.0, 30 / r2, 0.0]
    crossing = [-1.0, -1.0, 35 * math.sqrt(2) / r2, min(35 / U, horizon) / horizon]
    expected = torch.tensor([astern, crossing])  # nearest first: astern at 30 m, crossing 70 m
    assert torch.allclose(sensed[:, 5:9], expected, atol=1e-4)


def test_arpa_cpa_matches_the_pairs_cpa_in_a_sampled_fleet():
    """Over sampled six-ship scenes each slot's DCPA and TCPA are those of the sensed pair
    (:func:`colregs.pairwise_cpa`), whichever ship the slot holds."""
    env = ShipCollisionEnv(
        200,
        n_ships=6,
        sensing="arpa",
        sensing_k=3,
        sensing_range=1e4,
        seed=0,
        dtype=torch.float64,
    )
    td = env.rollout(5, constant_actions(env, torch.tensor([1.0, 0.3, 0, 0, 0])))[:, -1]
    info = td["next", *INFO]
    obs = td["next", *OBS]
    slots = obs[..., env.observation_layout["sensed"]].unflatten(-1, (3, env.sensing.features))
    dcpa, tcpa = pairwise_cpa(info["position"], info["velocity"])
    dist = torch.linalg.vector_norm(
        info["position"].unsqueeze(-3) - info["position"].unsqueeze(-2), dim=-1
    )
    index = dist.masked_fill(torch.eye(6, dtype=torch.bool), math.inf).argsort(-1)[..., :3]
    r2, horizon = env.encounter_cfg.r2, env.sensing.tcpa_horizon
    assert torch.allclose(slots[..., 7], dcpa.gather(-1, index) / r2, atol=1e-9)
    assert torch.allclose(
        slots[..., 8], tcpa.gather(-1, index).clamp(max=horizon) / horizon, atol=1e-9
    )


def test_ais_noise_has_the_configured_spread():
    sigma = 5.0
    env = ShipCollisionEnv(
        2000,
        n_ships=2,
        sensing="ais",
        sensing_k=1,
        seed=0,
        sensing_position_noise=sigma,
        dtype=torch.float64,
    )
    exact = ShipCollisionEnv(
        2000, n_ships=2, sensing="ais", sensing_k=1, seed=0, dtype=torch.float64
    )
    sl = env.observation_layout["sensed"]
    noisy = env.reset()[OBS][..., sl][..., :2]
    clean = exact.reset()[OBS][..., sl][..., :2]
    err = ((noisy - clean) * env.encounter_cfg.r2).flatten()
    # each body-frame component is N(0, σ²); the sample std of 8000 values is within 4σ/√(2n)
    assert abs(float(err.std()) - sigma) < 4 * sigma / math.sqrt(2 * err.numel())


def test_ais_dropout_hides_ships():
    env = ShipCollisionEnv(2000, n_ships=2, sensing="ais", sensing_k=1, sensing_dropout=0.4, seed=0)
    present = env.reset()[OBS][..., env.observation_layout["sensed"]][..., -1]
    share = float(present.mean())
    assert abs(share - 0.6) < 4 * math.sqrt(0.24 / present.numel())


# ---- safe distance -------------------------------------------------------------------------------
def test_r_safe_charges_ships_inside_the_safe_distance(tmp_path):
    """Two parallel ships 1.5 L apart: each pays r_safe·(1 − 1.5/2) per step more."""
    cases = [{"ships": [ship(0, 0, 0, [200, 0]), ship(0, 1.5 * L, 0, [200, 1.5 * L])]}]
    file = write(tmp_path, cases)
    rewards = []
    for r_safe in (0.0, 1.0):
        env = ShipCollisionEnv(1, n_ships=2, file=file, seed=0, r_safe=r_safe)
        td = env.rollout(1, constant_actions(env, torch.tensor([0.0, 0, 0, 0, 0])))
        rewards.append(float(td["next", "ships", "reward"][0, 0, 0, 0]))
    depth = 1.0 - 1.5 / 2.0
    assert rewards[0] - rewards[1] == pytest.approx(2 * depth, abs=0.02)  # the team reward
    # a wider penalty domain (3 L): the reward of safe_distance=3, the metrics' domain kept at 2 L
    wide = {}
    for domain in ({"r_safe_distance": 3.0}, {"safe_distance": 3.0}):
        env = ShipCollisionEnv(1, n_ships=2, file=file, seed=0, r_safe=1.0, **domain)
        td = env.rollout(1, constant_actions(env, torch.tensor([0.0, 0, 0, 0, 0])))
        wide[next(iter(domain))] = float(td["next", "ships", "reward"][0, 0, 0, 0])
        assert env.constants.r_safe_distance == pytest.approx(3.0 * L)
    assert wide["r_safe_distance"] == wide["safe_distance"]
    assert rewards[0] - wide["r_safe_distance"] == pytest.approx(2 * (1 - 1.5 / 3), abs=0.02)


def test_closest_approach_summary():
    closest = torch.tensor([0.5, 1.5, 1.5, 2.5, 4.0])
    out = closest_approach_summary(closest)
    assert out["median"] == 1.5 and out["episodes"] == 5
    assert (out["below_1L"], out["below_2L"], out["below_3L"]) == (0.2, 0.6, 0.8)


# ---- mixed fleet sizes ---------------------------------------------------------------------------
def test_fleet_sizes_mix_and_absent_ships_do_not_exist():
    env = ShipCollisionEnv(3000, n_ships=6, fleet_sizes=[2, 4, 6], sensing="ais", seed=0)
    td = env.reset()
    present = td["ships", "present"]
    counts = present.sum(-1)
    for size in (2, 4, 6):  # uniform over the list: 4 sigma of a binomial share
        assert abs(float((counts == size).float().mean()) - 1 / 3) < 4 * math.sqrt(2 / 9 / 3000)
    assert bool((present == (torch.arange(6) < counts.unsqueeze(-1))).all())  # the first N ships
    obs = td[OBS]
    assert bool((obs[~present] == 0).all()) and bool(
        (td["ships", "message_in"][~present] == 0).all()
    )
    # nobody senses an absent ship: the sensed slots hold at most N - 1 ships
    sensed = obs[..., env.observation_layout["sensed"]].unflatten(-1, (3, SENSED_FEATURES))
    assert bool((sensed[..., -1].sum(-1) <= (counts - 1).clamp(max=3).unsqueeze(-1)).all())
    # two-ship episodes come from the encounter sampler, with its encounter types
    two = counts == 2
    assert set(td[INFO]["encounter"][two][:, 0, 1].tolist()) == {1, 2, 3}
    rollout = env.rollout(40, constant_actions(env, torch.tensor([1.0, 0, 0, 0, 0])))
    assert float(rollout["next", *INFO, "min_separation"].min()) < 1e4  # only present pairs
    absent = ~rollout["ships", "present"]  # the rollout's own episodes
    far = rollout["next", *INFO, "position"][absent]
    assert bool((far.abs() > 5e4).any(-1).all())  # absent ships stay far away


def test_a_fleet_size_listed_twice_is_drawn_twice_as_often():
    env = ShipCollisionEnv(3000, n_ships=4, fleet_sizes=[2, 2, 4], seed=0)
    counts = env.reset()["ships", "present"].sum(-1)
    share = float((counts == 2).float().mean())  # 2/3, within 4 sigma of a binomial share
    assert abs(share - 2 / 3) < 4 * math.sqrt(2 / 9 / 3000)
    assert set(counts.tolist()) == {2, 4}


def test_fleet_sizes_must_fit_the_fleet():
    with pytest.raises(ConfigError, match=r"scenario\.fleet_sizes=7"):
        ShipCollisionEnv(2, n_ships=6, fleet_sizes=[2, 7])


@pytest.mark.parametrize("sizes", [None, [3, 5]])
def test_random_ring_bearings_keep_the_minimum_gap(sizes):
    env = ShipCollisionEnv(
        500, n_ships=5, ring_bearings="random", ring_min_gap_deg=20.0, fleet_sizes=sizes, seed=0
    )
    td = env.reset()
    pos = td[INFO]["position"]
    present = td["ships", "present"] if sizes else torch.ones(pos.shape[:2], dtype=torch.bool)
    bearing = torch.atan2(pos[..., 1], pos[..., 0])
    for b, p in zip(bearing, present, strict=True):
        angles = torch.sort(b[p]).values
        gaps = torch.diff(torch.cat((angles, angles[:1] + 2 * math.pi)))
        assert float(gaps.min()) >= math.radians(20.0) - 1e-4
    radius = torch.linalg.vector_norm(pos, dim=-1)[present]
    assert float(radius.max() - radius.min()) < env.encounter_cfg.r2  # all start around P
    evenly = ShipCollisionEnv(500, n_ships=5, seed=0).reset()[INFO]["position"]
    assert not torch.allclose(evenly, pos)


def test_random_ring_gaps_must_fit_the_circle():
    with pytest.raises(ConfigError, match=r"scenario\.ring_min_gap_deg=60"):
        ShipCollisionEnv(2, n_ships=6, ring_bearings="random", ring_min_gap_deg=60.0)


def test_overtaking_goal_gap_separates_the_overtaking_goals():
    """The paper's geometry puts the overtaking goals (1 − ρ)·30 m ≈ 9–14 m apart; with
    overtaking_goal_gap = 21 m they are 21 m apart (less the ±1° heading jitter's share)."""
    only_overtaking = {"weight_head_on": 0.0, "weight_crossing": 0.0}
    gaps = {}
    for gap in (None, 21.0):
        env = ShipCollisionEnv(2000, overtaking_goal_gap=gap, seed=0, **only_overtaking)
        goal = env.reset()[INFO]["goal"]
        gaps[gap] = torch.linalg.vector_norm(goal[:, 0] - goal[:, 1], dim=-1)
    assert 10.0 < float(gaps[None].median()) < 13.0  # 11.6 m on average (docs/scenarios.md)
    assert float(gaps[21.0].min()) > 20.5
