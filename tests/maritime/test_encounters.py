"""Encounter sampler of the collision scenario, checked with the COLREGs classifier."""

import math

import pytest
import torch

from marine_rl.config.scenario import EncounterConfig
from marine_rl.config.schema import validate
from marine_rl.errors import ConfigError
from marine_rl.maritime.colregs import Encounter, classify_encounter, heading_vector
from marine_rl.maritime.encounters import (
    EncounterSample,
    sample_encounters,
    sample_fleet,
    straight_line_min_distance,
)

N = 30_000
COLLISION_DISTANCE = 7.0  # L = 2·S_r (paper §4.2)
EPISODE_S = 140.0  # 40 control steps of 3.5 s
TYPES = (Encounter.HEAD_ON, Encounter.CROSSING, Encounter.OVERTAKING)
SPEED = 1.179  # m/s: the usv7 cruise speed (the env passes the ship's; the config default is None)


def classify(s: EncounterSample):
    pos, head, speed = s.position, s.heading, s.speed
    return classify_encounter(
        pos[..., 0, :], head[..., 0], pos[..., 1, :], head[..., 1], speed[..., 0], speed[..., 1]
    )


@pytest.fixture(scope="module")
def sample64() -> EncounterSample:
    return sample_encounters(
        EncounterConfig(speed=SPEED), (N,), torch.Generator().manual_seed(0), dtype=torch.float64
    )


def test_shapes_and_dtypes():
    s = sample_encounters(EncounterConfig(speed=SPEED), (4, 3), torch.Generator().manual_seed(0))
    assert s.batch_size == torch.Size([4, 3])
    assert s.position.shape == s.goal.shape == (4, 3, 2, 2)
    assert s.heading.shape == s.speed.shape == s.rev_fraction.shape == s.radius.shape == (4, 3, 2)
    assert s.meeting_point.shape == (4, 3, 2) and s.encounter.shape == (4, 3)
    assert s.position.dtype == torch.float32 and s.encounter.dtype == torch.long
    assert bool((s.meeting_point == 0).all())
    # indexing for partial resets works like a TensorDict
    assert s[torch.tensor([True, False, True, False])].batch_size == torch.Size([2, 3])


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_classifier_agrees_and_frequencies_match_weights(dtype):
    s = sample_encounters(
        EncounterConfig(speed=SPEED), (N,), torch.Generator().manual_seed(0), dtype=dtype
    )
    lab = classify(s).encounter
    # the sampler's types are the types the COLREGs classifier assigns to the initial geometry
    assert torch.equal(lab, s.encounter)
    freq = torch.bincount(lab, minlength=4).double() / N
    print(f"\n{dtype} classifier frequencies (none, head-on, crossing, overtaking):", freq.tolist())
    # binomial σ at p = 1/3, n = 30 000 is 0.27 points: ±1.5 points is > 5σ
    assert freq[int(Encounter.NONE)] == 0.0
    for e in TYPES:
        assert abs(freq[int(e)].item() - 1 / 3) < 0.015


def test_unequal_weights():
    cfg = EncounterConfig(
        speed=SPEED, weight_head_on=0.5, weight_crossing=0.0, weight_overtaking=2.0
    )
    s = sample_encounters(cfg, (N,), torch.Generator().manual_seed(1), dtype=torch.float64)
    freq = torch.bincount(classify(s).encounter, minlength=4).double() / N
    # p = 0.2 and 0.8: σ = 0.23 points
    assert freq[int(Encounter.CROSSING)] == 0.0
    assert abs(freq[int(Encounter.HEAD_ON)].item() - 0.2) < 0.015
    assert abs(freq[int(Encounter.OVERTAKING)].item() - 0.8) < 0.015


def test_straight_sailing_collides_in_most_episodes(sample64):
    s = sample64
    lab = classify(s).encounter
    d = straight_line_min_distance(s, EPISODE_S)
    shares = {e.name: (d[lab == int(e)] < COLLISION_DISTANCE).double().mean().item() for e in TYPES}
    print("\nshare of straight-line closest approach < 7 m:", shares)
    # measured with seed 0: HEAD_ON 1.000, CROSSING 0.807, OVERTAKING 1.000
    for e in TYPES:
        assert shares[e.name] >= 0.6
    # sampled at the 0.25 s physics step the picture is the same
    d_step = straight_line_min_distance(s, EPISODE_S, dt=0.25)
    assert bool((d_step >= d - 1e-9).all()) and (d_step - d).max() < 0.6


def test_bow_crossing_occurs(sample64):
    s = sample64
    crossing = classify(s).encounter == int(Encounter.CROSSING)
    spread = (s.radius[..., 0] - s.radius[..., 1]).abs()
    bow = crossing & (spread > 23.7)  # the paper's threshold (§5.3)
    share = bow.double().sum() / crossing.double().sum()
    print(f"\nshare of crossings with |R_a - R_b| > 23.7 m: {share:.3f}")  # measured 0.12
    assert 0.05 < share < 0.3
    # and those mostly clear each other when sailing straight
    d = straight_line_min_distance(s, EPISODE_S)
    assert (d[bow] >= COLLISION_DISTANCE).double().mean() > 0.5


def test_geometry(sample64):
    s, cfg = sample64, EncounterConfig(speed=SPEED)
    dist = torch.linalg.vector_norm(s.position - s.meeting_point.unsqueeze(-2), dim=-1)
    assert torch.allclose(dist, s.radius)
    assert bool((s.radius >= cfg.r1 - 1e-9).all()) and bool((s.radius <= cfg.r2 + 1e-9).all())
    h = heading_vector(s.heading)
    to_p = s.meeting_point.unsqueeze(-2) - s.position
    # courses pass P within R·sin(heading jitter)
    cross_track = (h[..., 0] * to_p[..., 1] - h[..., 1] * to_p[..., 0]).abs()
    assert bool(
        (cross_track <= s.radius * math.sin(math.radians(cfg.heading_jitter_deg)) + 1e-9).all()
    )
    # goals beyond P along the course
    along = ((s.goal - s.meeting_point.unsqueeze(-2)) * h).sum(-1)
    assert bool((along > 0.9 * cfg.goal_distance * s.rev_fraction).all())
    # speeds: equal in head-on / crossing; in overtaking the ship astern is faster
    lab = classify(s)
    ot = s.encounter == int(Encounter.OVERTAKING)
    assert bool((s.speed[~ot] == cfg.speed).all())
    slow = s.rev_fraction[ot].amin(-1)
    assert bool((slow >= cfg.overtaken_speed_ratio_min).all())
    assert bool((slow <= cfg.overtaken_speed_ratio_max).all())
    assert torch.equal(lab.role_a[ot].bool(), s.speed[ot][:, 0] > s.speed[ot][:, 1])
    # both roles occur for ship 0: crossing from starboard (0 gives way) and from port
    cr = s.encounter == int(Encounter.CROSSING)
    give0 = lab.role_a[cr].double().mean().item()
    assert abs(give0 - 0.5) < 0.03  # σ = 0.5 points at n ≈ 10 000
    assert abs(lab.role_a[ot].double().mean().item() - 0.5) < 0.03
    # time for each ship to reach P at its nominal speed: roughly 40–80 s
    t_p = s.radius / s.speed
    assert t_p.min() > 35.0 and t_p.max() < 90.0


def test_reproducible():
    cfg = EncounterConfig(speed=SPEED)
    a = sample_encounters(cfg, (64,), torch.Generator().manual_seed(7))
    b = sample_encounters(cfg, (64,), torch.Generator().manual_seed(7))
    c = sample_encounters(cfg, (64,), torch.Generator().manual_seed(8))
    for name in ("position", "heading", "goal", "speed", "radius", "encounter"):
        assert torch.equal(getattr(a, name), getattr(b, name))
    assert not torch.equal(a.position, c.position)


def test_straight_line_min_distance_by_hand():
    # head-on, 100 m apart at 1 m/s each: meet at t = 50 s
    s = EncounterSample(
        position=torch.tensor([[[-50.0, 0.0], [50.0, 0.0]]]),
        heading=torch.tensor([[0.0, math.pi]]),
        goal=torch.zeros(1, 2, 2),
        speed=torch.ones(1, 2),
        rev_fraction=torch.ones(1, 2),
        meeting_point=torch.zeros(1, 2),
        radius=torch.full((1, 2), 50.0),
        encounter=torch.tensor([int(Encounter.HEAD_ON)]),
        batch_size=[1],
    )
    assert straight_line_min_distance(s, 100.0).item() == pytest.approx(0.0, abs=1e-4)
    assert straight_line_min_distance(s, 20.0).item() == pytest.approx(60.0, abs=1e-4)
    # on a 3 s grid: t = 48 s (4 m) and 51 s (2 m)
    assert straight_line_min_distance(s, 100.0, dt=3.0).item() == pytest.approx(2.0, abs=1e-4)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"r1": 90.0, "r2": 90.0}, "r2"),
        ({"r1": 100.0, "r2": 90.0}, "r2"),
        ({"r1": -1.0}, "r1"),
        ({"weight_crossing": -0.1}, "weight_crossing"),
        ({"weight_head_on": 0.0, "weight_crossing": 0.0, "weight_overtaking": 0.0}, "weight"),
        ({"speed": 0.0}, "speed"),
        ({"overtaken_speed_ratio_max": 1.0}, "overtaken_speed_ratio_max"),
        ({"overtaken_speed_ratio_min": 0.3}, "overtaken_speed_ratio_min"),
        ({"bow_crossing_prob": 1.5}, "bow_crossing_prob"),
    ],
)
def test_config_validation(kwargs, field):
    cfg = EncounterConfig(**{"speed": SPEED, **kwargs})
    with pytest.raises(ConfigError, match=rf"^scenario\.{field}") as info:
        validate(cfg, "scenario.")
    assert "\n" not in str(info.value) and "allowed" in str(info.value)
    with pytest.raises(ConfigError, match=field):
        sample_encounters(cfg, (2,))


def test_default_config_is_valid():
    assert validate(EncounterConfig(), "scenario.") == EncounterConfig()
    assert validate(EncounterConfig(speed=SPEED), "scenario.") == EncounterConfig(speed=SPEED)


def test_sampler_needs_a_speed():
    # speed None means "the ship's cruise speed": the env fills it in, the sampler cannot
    assert EncounterConfig().speed is None
    for sample in (
        lambda: sample_encounters(EncounterConfig(), (2,)),
        lambda: sample_fleet(EncounterConfig(), 3, (2,)),
    ):
        with pytest.raises(ConfigError, match=r"scenario\.speed") as info:
            sample()
        assert "\n" not in str(info.value)
