"""Physics tests that a wrong MMG model would fail."""

import dataclasses
import math

import pytest
import torch

from marine_rl.dynamics.maneuvers import turning_circle
from marine_rl.dynamics.mmg import (
    DELTA,
    MMG,
    PSI,
    N,
    R,
    U,
    V,
    Y,
    initial_state,
    self_propulsion_revolutions,
)
from marine_rl.dynamics.params import ShipParams

PROFILES = ["usv7", "kvlcc2_l7"]
APPROACH = 1.179


@pytest.fixture(scope="module", params=PROFILES)
def params(request) -> ShipParams:
    return ShipParams.load(request.param)


def _straight_run(p: ShipParams, dtype=torch.float64, batch=(1,)):
    n_sp = self_propulsion_revolutions(p, APPROACH)
    return initial_state(batch, u=APPROACH, n=n_sp, dtype=dtype), n_sp


def test_dimensional_values_match_the_published_l7_model():
    # The Yasukawa & Yoshimura (2015) KVLCC2 coefficients made dimensional: model L7, ρ = 1025.
    p = ShipParams.load("kvlcc2_l7")
    assert p.mass == pytest.approx(3351.75, rel=1e-6)
    assert p.I_zG == pytest.approx(10264.7, rel=1e-4)
    assert p.m_x == pytest.approx(254.1, rel=1e-3)
    assert p.m_y == pytest.approx(2576.0, rel=1e-3)
    assert p.J_z == pytest.approx(6226.4, rel=1e-4)


@pytest.mark.parametrize(
    ("profile", "speed", "rps"),
    # Self-propulsion revolutions of the KVLCC2 hull (docs/dynamics.md).
    [
        ("kvlcc2_l7", 1.179, 11.85),
        ("kvlcc2_l7", 0.5, 5.03),
        ("usv7", 1.179, 4.08),
        ("usv7", 2.0, 6.93),
    ],
)
def test_self_propulsion_revolutions(profile, speed, rps):
    assert self_propulsion_revolutions(ShipParams.load(profile), speed) == pytest.approx(
        rps, abs=0.01
    )


def test_straight_run_at_self_propulsion_holds_speed(params):
    model = MMG(params, dt=0.25)
    state, n_sp = _straight_run(params)
    zero = torch.zeros(1, dtype=torch.float64)
    for _ in range(50):  # 200 s
        state = model.step(state, zero, zero + n_sp, 4.0)
    assert state[0, U].item() == pytest.approx(APPROACH, rel=1e-9)
    assert state[0, V].item() == 0.0
    assert state[0, R].item() == 0.0
    assert state[0, PSI].item() == 0.0
    assert state[0, Y].item() == 0.0


def test_starboard_rudder_turns_to_starboard(params):
    model = MMG(params, dt=0.25)
    state, n_sp = _straight_run(params)
    cmd = torch.tensor([math.radians(10.0)], dtype=torch.float64)
    state = model.step(state, cmd, cmd * 0 + n_sp, 10.0)
    assert state[0, R] > 0, "positive rudder must give a positive (starboard) yaw rate"
    assert state[0, PSI] > 0, "heading must increase (clockwise from north)"
    assert state[0, V] < 0, "in a starboard turn the midship slips to port (v_m < 0)"
    state = model.step(state, cmd, cmd * 0 + n_sp, 20.0)
    assert state[0, Y] > 0, "a ship heading north and turning to starboard moves east"


def test_port_and_starboard_turns_differ_only_through_the_asymmetric_coefficients(params):
    # The hull is laterally symmetric; only γ_R± and C_2± (flow straightening and wake, which
    # depend on the sign of the drift) break the mirror symmetry. With them made symmetric the
    # turns must be exact mirror images; with the real values they may differ, but little.
    sym = dataclasses.replace(
        params,
        gamma_R_plus=0.5 * (params.gamma_R_plus + params.gamma_R_minus),
        gamma_R_minus=0.5 * (params.gamma_R_plus + params.gamma_R_minus),
        C_2_plus=0.5 * (params.C_2_plus + params.C_2_minus),
        C_2_minus=0.5 * (params.C_2_plus + params.C_2_minus),
    )
    stb, port = (turning_circle(sym, 35.0, side, dt=0.25) for side in ("starboard", "port"))
    for key in ("advance_L", "transfer_L", "tactical_diameter_L"):
        assert getattr(stb, key) == pytest.approx(getattr(port, key), rel=1e-9)
    stb, port = (turning_circle(params, 35.0, side, dt=0.25) for side in ("starboard", "port"))
    for key in ("advance_L", "tactical_diameter_L"):
        a, b = getattr(stb, key), getattr(port, key)
        assert abs(a - b) / (0.5 * (a + b)) < 0.03, key


def test_density_cancels(params):
    # Every force is ∝ ρ and so is the mass (m = ρ∇): trajectories cannot depend on ρ.
    a = turning_circle(dataclasses.replace(params, rho=1000.0), 35.0, dt=0.25).trajectory
    b = turning_circle(dataclasses.replace(params, rho=1025.0), 35.0, dt=0.25).trajectory
    for key in ("x", "y", "heading_change", "u"):
        torch.testing.assert_close(
            torch.from_numpy(a[key]), torch.from_numpy(b[key]), rtol=1e-9, atol=1e-9
        )


def test_rk4_step_size_converges(params):
    coarse = turning_circle(params, 35.0, dt=0.25)
    fine = turning_circle(params, 35.0, dt=0.05)
    assert coarse.advance_L == pytest.approx(fine.advance_L, rel=0.01)
    assert coarse.tactical_diameter_L == pytest.approx(fine.tactical_diameter_L, rel=0.01)


def test_batch_equals_ships_run_one_by_one(params):
    gen = torch.Generator().manual_seed(0)
    B = 16
    model = MMG(params, dt=0.5)
    state = initial_state(
        (B,), u=torch.rand(B, generator=gen, dtype=torch.float64) * 1.5, dtype=torch.float64
    )
    state[:, PSI] = (torch.rand(B, generator=gen, dtype=torch.float64) - 0.5) * 6
    delta_cmd = (torch.rand(B, generator=gen, dtype=torch.float64) * 2 - 1) * params.delta_max
    n_cmd = torch.rand(B, generator=gen, dtype=torch.float64) * params.n_max
    batched = state
    for _ in range(6):
        batched = model.step(batched, delta_cmd, n_cmd, 3.0)
    for i in range(B):
        one = state[i : i + 1]
        for _ in range(6):
            one = model.step(one, delta_cmd[i : i + 1], n_cmd[i : i + 1], 3.0)
        torch.testing.assert_close(one[0], batched[i], rtol=1e-12, atol=1e-12)


def test_leading_batch_shape_is_free(params):
    model = MMG(params)
    state, n_sp = _straight_run(params, batch=(3, 4, 2))
    out = model.step(
        state,
        torch.zeros(3, 4, 2, dtype=torch.float64),
        torch.full((3, 4, 2), n_sp, dtype=torch.float64),
    )
    assert out.shape == (3, 4, 2, 8)


def test_float32_tracks_float64(params):
    f64 = turning_circle(params, 35.0, dt=0.25, dtype=torch.float64)
    f32 = turning_circle(params, 35.0, dt=0.25, dtype=torch.float32)
    for key in ("advance_L", "transfer_L", "tactical_diameter_L"):
        assert getattr(f32, key) == pytest.approx(getattr(f64, key), rel=1e-3), key


def test_rudder_reaches_command_at_its_rate_limit(params):
    model = MMG(params, dt=0.05)
    state, n_sp = _straight_run(params)
    order = torch.tensor([params.delta_max], dtype=torch.float64)
    t_full = params.delta_max / params.rudder_rate  # 35° / 15.68°/s = 2.232 s
    for t in (0.5, 1.0, 2.0):
        s = model.step(state, order, order * 0 + n_sp, t)
        assert s[0, DELTA].item() == pytest.approx(params.rudder_rate * t, rel=1e-12)
    s = model.step(state, order, order * 0 + n_sp, t_full + 0.1)
    assert s[0, DELTA].item() == pytest.approx(params.delta_max, rel=1e-12)
    # commands beyond the limit are clipped
    s = model.step(state, order * 3, order * 0 + n_sp, 10.0)
    assert s[0, DELTA].item() == pytest.approx(params.delta_max, rel=1e-12)


def test_propeller_follows_its_first_order_lag(params):
    model = MMG(params, dt=0.25)
    state = initial_state((1,), dtype=torch.float64)
    cmd = torch.tensor([params.n_max], dtype=torch.float64)
    s = model.step(state, cmd * 0, cmd, params.T_n_s)
    assert s[0, N].item() == pytest.approx(params.n_max * (1 - math.exp(-1.0)), rel=1e-12)
    s = model.step(state, cmd * 0, cmd * 2, 30.0)
    assert s[0, N].item() == pytest.approx(params.n_max, rel=1e-9)


def test_accelerates_from_rest_and_never_goes_astern(params):
    model = MMG(params, dt=0.25)
    state = initial_state((1,), dtype=torch.float64)
    full = torch.tensor([params.n_max], dtype=torch.float64)
    s = model.step(state, full * 0, full, 120.0)
    assert s[0, U] > 0.5
    stopped = model.step(s, full * 0, full * 0, 400.0)
    # coasting against a U² resistance decays as 1/t: slowly, but never below zero
    assert 0.0 <= stopped[0, U].item() < 0.35 * s[0, U].item()


@pytest.mark.parametrize("profile", PROFILES)
def test_no_nan_over_random_extreme_command_sequences(profile):
    # 10⁵ sequences: half start at rest (U = 0, n = 0), half at the top of the action range;
    # every 3 s control step draws a hard-over rudder and zero or full revolutions.
    torch.manual_seed(0)
    p = ShipParams.load(profile)
    model = MMG(p, dt=0.25)
    B = 100_000
    u0 = torch.where(torch.arange(B) < B // 2, 0.0, 1.5)
    state = initial_state((B,), u=u0, n=torch.where(u0 > 0, p.n_max, 0.0))
    for _ in range(30):
        rudder = (torch.randint(0, 3, (B,)) - 1).float() * p.delta_max * 1.5
        revs = torch.randint(0, 2, (B,)).float() * p.n_max * 1.5
        state = model.step(state, rudder, revs, 3.0)
        assert torch.isfinite(state).all()
        assert (state[:, U] >= 0).all()
    assert state[:, U].max() < 3.0


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no GPU")
def test_cuda_matches_cpu():
    p = ShipParams.load("usv7")
    model = MMG(p)
    state, n_sp = _straight_run(p, batch=(16,))
    cmd = torch.linspace(-p.delta_max, p.delta_max, 16, dtype=torch.float64)
    cpu = model.step(state, cmd, cmd * 0 + n_sp, 30.0)
    gpu = model.step(state.cuda(), cmd.cuda(), cmd.cuda() * 0 + n_sp, 30.0)
    torch.testing.assert_close(gpu.cpu(), cpu, rtol=1e-9, atol=1e-9)
