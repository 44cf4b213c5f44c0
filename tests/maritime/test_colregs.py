"""COLREGs geometry: bearings, CPA oracles, encounter classification, freezing, compliance."""

import math

import pytest
import torch

from marine_rl.maritime.colregs import (
    Encounter,
    classify_encounter,
    classify_pairwise,
    closest_approach,
    collision_risk,
    colregs_compliance,
    cpa,
    freeze_at_onset,
    heading_vector,
    pairwise_cpa,
    passed_astern,
    passing_side,
    relative_bearing,
    relative_course,
    turned_to_starboard,
    wrap_to_pi,
)

DTYPES = [torch.float32, torch.float64]
HO, CR, OT, NO = (
    int(e) for e in (Encounter.HEAD_ON, Encounter.CROSSING, Encounter.OVERTAKING, Encounter.NONE)
)


def t(x, dtype=torch.float64):
    return torch.tensor(x, dtype=dtype)


# ---------------------------------------------------------------------------------------------
# Angles
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_wrap_to_pi_range(dtype):
    x = torch.linspace(-20.0, 20.0, 4001, dtype=dtype)
    w = wrap_to_pi(x)
    assert bool((w > -math.pi).all()) and bool((w <= math.pi + 1e-6).all())
    assert torch.allclose(torch.cos(w), torch.cos(x), atol=1e-5)
    assert wrap_to_pi(t(-math.pi, dtype)).item() == pytest.approx(math.pi)


@pytest.mark.parametrize("dtype", DTYPES)
def test_relative_bearing_and_course(dtype):
    own = t([0.0, 0.0], dtype)
    north = t(0.0, dtype)
    # x north, y east: a ship due east of a north-heading ship is 90° to starboard
    assert relative_bearing(own, north, t([0.0, 100.0], dtype)).item() == pytest.approx(math.pi / 2)
    assert relative_bearing(own, north, t([0.0, -100.0], dtype)).item() == pytest.approx(
        -math.pi / 2
    )
    assert relative_bearing(own, north, t([-100.0, 0.0], dtype)).item() == pytest.approx(math.pi)
    east = t(math.pi / 2, dtype)
    assert relative_bearing(own, east, t([0.0, 100.0], dtype)).item() == pytest.approx(
        0.0, abs=1e-6
    )
    # a ship to the north of an east-heading ship lies on its port side
    assert relative_bearing(own, east, t([100.0, 0.0], dtype)).item() == pytest.approx(-math.pi / 2)
    assert relative_course(north, t(3 * math.pi / 2, dtype)).item() == pytest.approx(-math.pi / 2)
    # coincident positions: finite
    assert torch.isfinite(relative_bearing(own, north, own)).all()


# ---------------------------------------------------------------------------------------------
# CPA
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_cpa_head_on_oracle(dtype):
    # head-on 1000 m apart, 2 m/s each: TCPA 1000 / 4 = 250 s, DCPA 0
    dcpa, tcpa = cpa(
        t([0.0, 0.0], dtype), t([2.0, 0.0], dtype), t([1000.0, 0.0], dtype), t([-2.0, 0.0], dtype)
    )
    assert tcpa.item() == pytest.approx(250.0)
    assert dcpa.item() == pytest.approx(0.0, abs=1e-4)


@pytest.mark.parametrize("dtype", DTYPES)
def test_cpa_parallel_equal_speed(dtype):
    vel = 2.0 * heading_vector(t(0.3, dtype))
    dcpa, tcpa = cpa(t([0.0, 0.0], dtype), vel, t([0.0, 100.0], dtype), vel)
    assert tcpa.item() == 0.0
    assert dcpa.item() == pytest.approx(100.0)
    # zero velocities too, and the gradient-free path stays finite
    z = torch.zeros(2, dtype=dtype)
    dcpa, tcpa = cpa(z, z, t([3.0, 4.0], dtype), z)
    assert (dcpa.item(), tcpa.item()) == (pytest.approx(5.0), 0.0)


@pytest.mark.parametrize("dtype", DTYPES)
def test_cpa_offset_cases_by_hand(dtype):
    # a north at 1 m/s from the origin; b at (0, 50) heading west at 1 m/s.
    # p = (0, 50), v = (-1, -1): TCPA = -(p·v)/|v|² = 50/2 = 25 s; p + 25 v = (-25, 25): DCPA 25√2
    dcpa, tcpa = cpa(
        t([0.0, 0.0], dtype), t([1.0, 0.0], dtype), t([0.0, 50.0], dtype), t([0.0, -1.0], dtype)
    )
    assert tcpa.item() == pytest.approx(25.0)
    assert dcpa.item() == pytest.approx(25.0 * math.sqrt(2.0))
    # reciprocal courses 30 m abeam: p = (100, 30), v = (-2, 0): TCPA 50 s, DCPA 30 m
    dcpa, tcpa = cpa(
        t([0.0, 0.0], dtype), t([1.0, 0.0], dtype), t([100.0, 30.0], dtype), t([-1.0, 0.0], dtype)
    )
    assert (tcpa.item(), dcpa.item()) == (pytest.approx(50.0), pytest.approx(30.0))


@pytest.mark.parametrize("dtype", DTYPES)
def test_cpa_diverging_is_clamped(dtype):
    dcpa, tcpa = cpa(
        t([0.0, 0.0], dtype), t([1.0, 0.0], dtype), t([-10.0, 0.0], dtype), t([-1.0, 0.0], dtype)
    )
    assert tcpa.item() == 0.0
    assert dcpa.item() == pytest.approx(10.0)


def test_cpa_batched_and_pairwise():
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(7, 4, 2, generator=g) * 100
    vel = torch.rand(7, 4, 2, generator=g) - 0.5
    dcpa, tcpa = pairwise_cpa(pos, vel)
    assert dcpa.shape == tcpa.shape == (7, 4, 4)
    assert torch.allclose(dcpa, dcpa.transpose(-1, -2)) and torch.allclose(tcpa, tcpa.mT)
    d01, t01 = cpa(pos[:, 0], vel[:, 0], pos[:, 1], vel[:, 1])
    assert torch.allclose(dcpa[:, 0, 1], d01) and torch.allclose(tcpa[:, 0, 1], t01)
    risk = collision_risk(dcpa, tcpa, dcpa_max=20.0, tcpa_max=60.0)
    assert risk.dtype == torch.bool and risk.shape == (7, 4, 4)


# ---------------------------------------------------------------------------------------------
# Classification: canonical geometries
# ---------------------------------------------------------------------------------------------


def classify(pa, ha, pb, hb, ua=None, ub=None, dtype=torch.float64, **kw):
    sp = {} if ua is None else {"speed_a": t(ua, dtype), "speed_b": t(ub, dtype)}
    lab = classify_encounter(t(pa, dtype), t(ha, dtype), t(pb, dtype), t(hb, dtype), **sp, **kw)
    return lab.encounter.item(), lab.role_a.item(), lab.role_b.item()


@pytest.mark.parametrize("dtype", DTYPES)
def test_canonical_head_on(dtype):
    assert classify([0, 0], 0.0, [1000, 0], math.pi, 2.0, 2.0, dtype) == (HO, 1, 1)
    # 3° off reciprocal and slightly offset: still head-on, both give way
    assert classify([0, 0], 0.0, [1000, 20], math.radians(183), 2.0, 2.0, dtype) == (HO, 1, 1)


@pytest.mark.parametrize("dtype", DTYPES)
def test_canonical_crossing_from_starboard(dtype):
    # b north-east of a, heading west: a has b on its starboard side -> a gives way
    assert classify([0, 0], 0.0, [500, 500], -math.pi / 2, 1.0, 1.0, dtype) == (CR, 1, 0)
    # seen from b the same pair: b stand-on
    assert classify([500, 500], -math.pi / 2, [0, 0], 0.0, 1.0, 1.0, dtype) == (CR, 0, 1)


@pytest.mark.parametrize("dtype", DTYPES)
def test_canonical_crossing_from_port(dtype):
    # b north-west of a, heading east: b on a's port side -> a stands on, b gives way
    assert classify([0, 0], 0.0, [500, -500], math.pi / 2, 1.0, 1.0, dtype) == (CR, 0, 1)
    # shallow crossing from port (relative course 45°), collision course at equal speed
    h_b = math.pi / 4
    pb = (500 * (1 - math.cos(h_b)), -500 * math.sin(h_b))
    assert classify([0, 0], 0.0, pb, h_b, 1.0, 1.0, dtype) == (CR, 0, 1)


@pytest.mark.parametrize("dtype", DTYPES)
def test_canonical_overtaking(dtype):
    # a astern of b on the same course and faster: a overtakes and gives way
    assert classify([0, 0], 0.0, [100, 0], 0.0, 2.0, 1.0, dtype) == (OT, 1, 0)
    assert classify([100, 0], 0.0, [0, 0], 0.0, 1.0, 2.0, dtype) == (OT, 0, 1)
    # coming up from 30° abaft b's beam (b heading east, a south-west of it, converging)
    assert classify([-50, -30], math.radians(60), [0, 0], math.pi / 2, 2.0, 1.0, dtype) == (
        OT,
        1,
        0,
    )
    # geometric mode (no speeds): the ship astern is the overtaking one
    assert classify([0, 0], 0.0, [100, 0], 0.1, dtype=dtype) == (OT, 1, 0)


@pytest.mark.parametrize("dtype", DTYPES)
def test_canonical_no_encounter(dtype):
    # far apart, beyond the range gate
    assert classify([0, 0], 0.0, [5000, 0], math.pi, 2.0, 2.0, dtype, max_range=1000.0)[0] == NO
    # diverging: reciprocal courses after passing
    assert classify([0, 0], 0.0, [-100, 0], math.pi, 2.0, 2.0, dtype) == (NO, 0, 0)
    # same course and speed: never closing, so no overtaking
    assert classify([0, 0], 0.0, [100, 0], 0.0, 1.0, 1.0, dtype) == (NO, 0, 0)
    # stern to stern, geometric mode
    assert classify([0, 0], math.pi, [100, 0], 0.0, dtype=dtype) == (NO, 0, 0)
    # coincident
    assert classify([5, 5], 0.0, [5, 5], 1.0, 1.0, 1.0, dtype) == (NO, 0, 0)


# ---------------------------------------------------------------------------------------------
# Classification: pair consistency over random pairs
# ---------------------------------------------------------------------------------------------


def _random_pairs(n, dtype, seed=0):
    g = torch.Generator().manual_seed(seed)
    pos_a = (torch.rand(n, 2, generator=g, dtype=dtype) - 0.5) * 400
    pos_b = (torch.rand(n, 2, generator=g, dtype=dtype) - 0.5) * 400
    h_a = (torch.rand(n, generator=g, dtype=dtype) - 0.5) * 4 * math.pi
    h_b = (torch.rand(n, generator=g, dtype=dtype) - 0.5) * 4 * math.pi
    u_a = 0.3 + 2 * torch.rand(n, generator=g, dtype=dtype)
    u_b = 0.3 + 2 * torch.rand(n, generator=g, dtype=dtype)
    return pos_a, h_a, pos_b, h_b, u_a, u_b


def _assert_consistent(ab, ba):
    assert torch.equal(ab.encounter, ba.encounter)
    assert torch.equal(ab.role_a, ba.role_b) and torch.equal(ab.role_b, ba.role_a)
    n_give = ab.role_a + ab.role_b
    enc = ab.encounter
    assert bool((n_give[enc == HO] == 2).all())
    assert bool((n_give[enc == CR] == 1).all())
    assert bool((n_give[enc == OT] == 1).all())
    assert bool((n_give[enc == NO] == 0).all())


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("with_speed", [True, False])
def test_random_pairs_are_reconciled(dtype, with_speed):
    pos_a, h_a, pos_b, h_b, u_a, u_b = _random_pairs(20_000, dtype)
    sa, sb = (u_a, u_b) if with_speed else (None, None)
    ab = classify_encounter(pos_a, h_a, pos_b, h_b, sa, sb)
    ba = classify_encounter(pos_b, h_b, pos_a, h_a, sb, sa)
    _assert_consistent(ab, ba)
    counts = torch.bincount(ab.encounter, minlength=4)
    assert bool((counts[1:] > 0).all()), counts  # every type occurs among random pairs
    if with_speed:
        # no gaps: every closing pair gets a COLREGs label
        closing = (
            (pos_b - pos_a)
            * (u_b[:, None] * heading_vector(h_b) - u_a[:, None] * heading_vector(h_a))
        ).sum(-1) < 0
        assert bool((ab.encounter[closing] != NO).all())
        assert bool((ab.encounter[~closing] == NO).all())


def test_crossing_give_way_has_other_on_starboard_on_collision_courses():
    # on an exact collision course the give-way ship is the one that sees the other to starboard
    g = torch.Generator().manual_seed(3)
    n = 20_000
    h_a = torch.rand(n, generator=g, dtype=torch.float64) * 2 * math.pi
    h_b = torch.rand(n, generator=g, dtype=torch.float64) * 2 * math.pi
    u_a = 0.5 + torch.rand(n, generator=g, dtype=torch.float64)
    u_b = 0.5 + torch.rand(n, generator=g, dtype=torch.float64)
    tc = 50 + 100 * torch.rand(n, generator=g, dtype=torch.float64)
    meet = (torch.rand(n, 2, generator=g, dtype=torch.float64) - 0.5) * 100
    pos_a = meet - (u_a * tc)[:, None] * heading_vector(h_a)
    pos_b = meet - (u_b * tc)[:, None] * heading_vector(h_b)
    lab = classify_encounter(pos_a, h_a, pos_b, h_b, u_a, u_b)
    crossing = lab.encounter == CR
    assert crossing.float().mean() > 0.5
    starboard = relative_bearing(pos_a, h_a, pos_b) > 0
    assert torch.equal(lab.role_a[crossing].bool(), starboard[crossing])


@pytest.mark.parametrize("dtype", DTYPES)
def test_pairwise_matches_pair_function(dtype):
    g = torch.Generator().manual_seed(1)
    b, n = 300, 5
    pos = (torch.rand(b, n, 2, generator=g, dtype=dtype) - 0.5) * 300
    head = torch.rand(b, n, generator=g, dtype=dtype) * 2 * math.pi
    speed = 0.5 + torch.rand(b, n, generator=g, dtype=dtype)
    enc, role = classify_pairwise(pos, head, speed)
    assert enc.shape == role.shape == (b, n, n) and enc.dtype == torch.long
    assert torch.equal(enc, enc.mT)
    assert bool((enc.diagonal(dim1=-2, dim2=-1) == NO).all())
    give = role + role.mT
    assert bool((give[enc == HO] == 2).all()) and bool((give[enc == CR] == 1).all())
    assert bool((give[enc == OT] == 1).all()) and bool((give[enc == NO] == 0).all())
    lab = classify_encounter(pos[:, 1], head[:, 1], pos[:, 3], head[:, 3], speed[:, 1], speed[:, 3])
    assert torch.equal(enc[:, 1, 3], lab.encounter)
    assert torch.equal(role[:, 1, 3], lab.role_a) and torch.equal(role[:, 3, 1], lab.role_b)


def test_classify_requires_both_speeds():
    z = torch.zeros(2)
    with pytest.raises(ValueError):
        classify_encounter(z, torch.tensor(0.0), z + 1, torch.tensor(0.0), torch.tensor(1.0), None)


# ---------------------------------------------------------------------------------------------
# Freezing at the onset of risk
# ---------------------------------------------------------------------------------------------


def test_freeze_at_onset_sequence():
    # per step: (current label, current role, risk, release)
    steps = [
        (CR, 1, False, False),  # no risk: pass-through, not frozen
        (CR, 1, True, False),  # onset: frozen CR / give-way
        (HO, 1, True, False),  # label flickers: kept
        (NO, 0, False, False),  # risk gone, not released: kept
        (NO, 0, True, True),  # released; current NONE never freezes
        (OT, 0, True, False),  # new onset
    ]
    expected = [
        (CR, 1, False, False),
        (CR, 1, True, True),
        (CR, 1, True, False),
        (CR, 1, True, False),
        (NO, 0, False, False),
        (OT, 0, True, True),
    ]
    enc = torch.tensor([NO])
    role = torch.tensor([0])
    frozen = torch.tensor([False])
    for (e, r, risk, rel), exp in zip(steps, expected, strict=True):
        out = freeze_at_onset(
            enc,
            role,
            frozen,
            torch.tensor([e]),
            torch.tensor([r]),
            torch.tensor([risk]),
            torch.tensor([rel]),
        )
        enc, role, frozen = out.encounter, out.role, out.frozen
        assert (enc.item(), role.item(), frozen.item(), out.onset.item()) == exp


# ---------------------------------------------------------------------------------------------
# Compliance over trajectories
# ---------------------------------------------------------------------------------------------


def rollout(pos0, headings, speed, dt=1.0):
    """Kinematic rollout: ``headings [T, n]`` [rad], ``speed [n]`` → positions ``[T, n, 2]``."""
    vel = speed[None, :, None] * heading_vector(headings)  # [T, n, 2]
    steps = torch.cumsum(vel[:-1] * dt, dim=0)
    return torch.cat((pos0[None], pos0[None] + steps), dim=0)


def schedule(t_len, initial, final, t_turn):
    """Heading schedule ``[T, n]``: ``initial`` until ``t_turn``, then ``final`` (per ship)."""
    steps = torch.arange(t_len)[:, None]
    return torch.where(steps < t_turn, torch.tensor(initial), torch.tensor(final))


def test_head_on_compliance():
    t_len, speed = 120, torch.tensor([1.0, 1.0], dtype=torch.float64)
    pos0 = torch.tensor([[-60.0, 0.0], [60.0, 1.0]], dtype=torch.float64)
    turn = math.radians(30)
    good = schedule(t_len, [0.0, math.pi], [turn, math.pi + turn], 10).double()
    bad = schedule(t_len, [0.0, math.pi], [0.0, math.pi + turn], 10).double()  # 0 holds course
    headings = torch.stack((good, bad))  # batch of two episodes
    pos = torch.stack((rollout(pos0, good, speed), rollout(pos0, bad, speed)))
    enc = torch.full((2, 2, 2), HO)
    role = torch.ones(2, 2, 2, dtype=torch.long)
    out = colregs_compliance(pos, headings, enc, role)
    assert out.ship_compliant.tolist() == [[True, True], [False, True]]
    assert out.ship_obligated.all()
    _, t_cpa = closest_approach(pos)
    side = passing_side(pos, headings, t_cpa)
    assert bool((side[0, 0, 1] < 0) & (side[0, 1, 0] < 0))  # port to port


def test_crossing_compliance():
    t_len = 150
    speed = torch.tensor([1.0, 1.0], dtype=torch.float64)
    pos0 = torch.tensor([[-60.0, 0.0], [0.0, 60.0]], dtype=torch.float64)  # 1 from 0's starboard
    west = -math.pi / 2
    episodes = [
        schedule(t_len, [0.0, west], [math.radians(60), west], 5),  # starboard, passes astern
        schedule(t_len, [0.0, west], [math.radians(5), west], 5),  # not readily apparent
        schedule(t_len, [0.0, west], [math.radians(-60), west], 5),  # to port
    ]
    headings = torch.stack(episodes).double()
    pos = torch.stack([rollout(pos0, h, speed) for h in headings])
    lab = classify_encounter(
        pos[:, 0, 0], headings[:, 0, 0], pos[:, 0, 1], headings[:, 0, 1], speed[0], speed[1]
    )
    assert lab.encounter.tolist() == [CR] * 3 and lab.role_a.tolist() == [1] * 3
    enc = torch.full((3, 2, 2), CR)
    role = torch.tensor([[0, 1], [0, 0]]).expand(3, 2, 2)
    out = colregs_compliance(pos, headings, enc, role)
    assert out.compliant[:, 0, 1].tolist() == [True, False, False]
    assert out.ship_compliant[:, 1].all()  # the stand-on ship has no duty
    assert out.ship_obligated.tolist() == [[True, False]] * 3
    _, t_cpa = closest_approach(pos)
    assert passed_astern(pos, headings, t_cpa)[0, 0, 1]


def test_overtaking_compliance_either_side_and_valid_mask():
    t_len = 100
    speed = torch.tensor([2.0, 1.0], dtype=torch.float64)
    pos0 = torch.tensor([[0.0, 0.0], [60.0, 0.0]], dtype=torch.float64)
    h = schedule(t_len, [0.0, 0.0], [math.radians(-25), 0.0], 10).double()
    pos = rollout(pos0, h, speed)
    enc = torch.full((2, 2), OT)
    role = torch.tensor([[0, 1], [0, 0]])
    assert colregs_compliance(pos, h, enc, role).compliant[0, 1]
    assert not colregs_compliance(pos, h, enc, role, overtaking_either_side=False).compliant[0, 1]
    # steps outside ``valid`` do not count: the turn at step 10 is masked away
    valid = torch.arange(t_len) < 10
    assert not colregs_compliance(pos, h, enc, role, valid=valid).compliant[0, 1]


def test_turned_to_starboard_unwraps_heading():
    # heading crosses ±π while turning 40° to starboard: 170° → 210° (= −150°)
    h = torch.tensor([math.radians(170), math.radians(190), math.radians(-150)])[:, None]
    h = h.expand(3, 2).contiguous()
    start = torch.zeros(2, 2, dtype=torch.long)
    end = torch.full((2, 2), 2)
    assert turned_to_starboard(h, start, end, min_change=math.radians(39)).all()
    assert not turned_to_starboard(h, start, end, min_change=math.radians(41)).any()
