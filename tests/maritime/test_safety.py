"""The runtime safety filter: its prediction, its COLREGs rules, and ships it keeps apart."""

import math

import pytest
import torch
from torchrl.envs import TransformedEnv

from marine_rl.algos.pid import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.maritime.colregs import GIVE_WAY, Encounter, pairwise_cpa
from marine_rl.maritime.safety import (
    PREDICTION_DT,
    YAW_EXPONENT,
    YAW_GAIN,
    RudderSafetyFilter,
    choose_rudder,
    commanded_paths,
)

HO, CR, OT = (int(e) for e in (Encounter.HEAD_ON, Encounter.CROSSING, Encounter.OVERTAKING))
INFO = ("ships", "info")


def _closest(paths: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(distance, time) of each ordered pair's closest predicted approach ``[..., n, n]`` from
    the paths ``[..., n, 1, T, 2]`` of one command each."""
    paths = paths[..., 0, :, :]
    gap = torch.linalg.vector_norm(paths.unsqueeze(-3) - paths.unsqueeze(-4), dim=-1)
    d, k = gap.min(-1)
    return d, k * PREDICTION_DT


def test_without_turning_the_prediction_is_the_straight_line_cpa():
    g = torch.Generator().manual_seed(0)
    position = 100 * torch.rand(256, 3, 2, generator=g, dtype=torch.float64)
    velocity = 2 * torch.rand(256, 3, 2, generator=g, dtype=torch.float64) - 1
    horizon, straight = 200.0, torch.zeros(256, 3, dtype=torch.float64)
    midships = straight.unsqueeze(-1)  # rudder command 0, no yaw: a straight line
    dcpa, tcpa = _closest(commanded_paths(position, velocity, straight, midships, horizon, 7.0))
    exact_d, exact_t = pairwise_cpa(position, velocity)
    inside = exact_t < horizon - PREDICTION_DT
    relative = torch.linalg.vector_norm(velocity.unsqueeze(-2) - velocity.unsqueeze(-3), dim=-1)
    # sampled every PREDICTION_DT s: the true CPA lies within half a sample of one
    assert bool(inside.any())
    assert bool((dcpa >= exact_d - 1e-9)[inside].all())
    assert bool((dcpa - exact_d <= 0.5 * PREDICTION_DT * relative + 1e-9)[inside].all())
    assert bool(((tcpa - exact_t).abs() <= 0.5 * PREDICTION_DT + 1e-9)[inside].all())


def test_a_ship_holding_its_turn_is_predicted_on_its_circle():
    """Heading north at U, turning to starboard at r with the rudder command that holds r, a
    ship is at (U/r, U/r) after a quarter circle, (π/2)/r seconds on; an anchored ship there is
    met at that time."""
    U, r, L = 1.2, 0.02, 7.0
    holding = (r * L / (YAW_GAIN * U)) ** (1 / YAW_EXPONENT)  # steady yaw rate r
    position = torch.tensor([[[0.0, 0.0], [U / r, U / r]]], dtype=torch.float64)
    velocity = torch.tensor([[[U, 0.0], [0.0, 0.0]]], dtype=torch.float64)
    yaw = torch.tensor([[r, 0.0]], dtype=torch.float64)
    command = torch.tensor([[[holding], [0.0]]], dtype=torch.float64)
    dcpa, tcpa = _closest(commanded_paths(position, velocity, yaw, command, 90.0, L))
    assert float(dcpa[0, 0, 1]) < 0.02 * U / r  # on the arc, not the tangent (25 m off at t)
    assert abs(float(tcpa[0, 0, 1]) - math.pi / 2 / r) <= PREDICTION_DT
    midships = torch.zeros_like(command)  # rudder amidships: the turn dies out
    straighter, _ = _closest(commanded_paths(position, velocity, yaw, midships, 90.0, L))
    assert float(straighter[0, 0, 1]) > 0.3 * U / r


@pytest.mark.parametrize("command", [0.5, 1.0, -1.0])
def test_the_yaw_model_follows_the_hull(command):
    """From a straight run, the distance sailed sideways under a held rudder command after 5
    and 8 steps (20 s, 32 s): the prediction within 20% of the env's MMG ships."""
    env = ShipCollisionEnv(1, seed=0, weight_crossing=0.0, weight_overtaking=0.0)
    td = env.reset()
    info = td[INFO]
    start = info["position"][0, 0].clone()
    predicted = commanded_paths(
        info["position"],
        info["velocity"],
        info["yaw_rate"],
        torch.full((1, 2, 1), command),
        32.0,
        env.params.L,
    )[0, 0, 0]
    heading = math.atan2(*info["velocity"][0, 0].flip(-1).tolist())
    side = torch.tensor([-math.sin(heading), math.cos(heading)])  # starboard unit vector
    action = torch.zeros(1, 2, 5)
    action[..., 1] = command
    for step in range(1, 9):
        td = env.step(td.set(("ships", "action"), action))["next"]
        if step in (5, 8):
            actual = float((td[INFO]["position"][0, 0] - start) @ side)
            model = float((predicted[round(4 * step / PREDICTION_DT)] - start) @ side)
            assert actual * command > 0 and abs(model - actual) <= 0.2 * abs(actual)


def _pair(p_b, v_a, v_b, encounter, role_a, role_b, policy=(0.0, 0.0)):
    """Two ships, a at the origin, holding course; keyword tensors for :func:`choose_rudder`."""
    enc = torch.tensor([[[0, encounter], [encounter, 0]]])
    return {
        "position": torch.tensor([[[0.0, 0.0], p_b]]),
        "velocity": torch.tensor([[v_a, v_b]]),
        "yaw_rate": torch.zeros(1, 2),
        "encounter": enc,
        "gives_way": torch.tensor([[[False, role_a == GIVE_WAY], [role_b == GIVE_WAY, False]]]),
        "policy": torch.tensor([policy]),
    }


LIMITS = {"distance": 14.0, "last_resort": 7.0, "horizon": 40.0, "length": 7.0}


@pytest.mark.parametrize(
    ("case", "changed", "sign"),
    [
        # head-on, bow to bow, 60 m apart: both give way, both turn to starboard
        (((60.0, 0.0), (1.0, 0.0), (-1.0, 0.0), HO, 1, 1), [True, True], [1, 1]),
        # crossing, b from a's starboard, crossing a's track ahead of it, CPA 10.6 m in 37 s:
        # a gives way (to starboard, astern of b); b stands on (the CPA is outside 7 m)
        (((45.0, 30.0), (1.0, 0.0), (0.0, -1.0), CR, 1, 0), [True, False], [1, 0]),
        # a 10 m nearer the crossing point: CPA 3.6 m, inside the last resort: b acts too
        (((35.0, 30.0), (1.0, 0.0), (0.0, -1.0), CR, 1, 0), [True, True], [1, 1]),
        # diverging, however close: nothing to do
        (((5.0, 0.0), (-1.0, 0.0), (1.0, 0.0), HO, 1, 1), [False, False], [0, 0]),
        # a CPA beyond the required distance: nothing to do
        (((60.0, 30.0), (1.0, 0.0), (-1.0, 0.0), HO, 1, 1), [False, False], [0, 0]),
    ],
)
def test_the_filter_changes_only_unsafe_commands_and_turns_to_starboard(case, changed, sign):
    command, change = choose_rudder(**_pair(*case), **LIMITS)
    assert change[0].tolist() == changed
    assert torch.sign(command[0]).tolist() == sign


def test_the_filter_keeps_a_safe_policy_command_and_changes_an_unsafe_one_minimally():
    """Head-on, 80 m apart, b 8 m to a's port (a port-to-port pass at 8 m, inside the 14 m):
    policies already turning hard to starboard are kept. a's turn to port, into b's path, while
    b holds its course becomes the nearest safe command, half starboard rudder, not hard over;
    each ship predicts the other under its policy's command: b, seeing a turn towards it, turns
    hard to starboard."""
    ho = ((80.0, -8.0), (1.0, 0.0), (-1.0, 0.0), HO, 1, 1)
    command, change = choose_rudder(**_pair(*ho, policy=(1.0, 1.0)), **LIMITS)
    assert not bool(change.any()) and command[0].tolist() == [1.0, 1.0]
    command, change = choose_rudder(**_pair(*ho, policy=(-0.3, 0.0)), **LIMITS)
    assert change[0].tolist() == [True, True]
    assert command[0].tolist() == [0.5, 1.0]


def test_an_overtaking_ship_may_keep_clear_to_port():
    """Overtaking with the overtaken ship 3 m to starboard: the overtaker may turn away to port
    (Rule 13 asks it to keep clear, on either side)."""
    ot = ((20.0, 3.0), (1.5, 0.0), (0.5, 0.0), OT, 1, 0)
    command, change = choose_rudder(**_pair(*ot), **LIMITS)
    assert bool(change[0, 0]) and float(command[0, 0]) < 0.0


@pytest.mark.parametrize(
    "weights",
    [
        {"weight_crossing": 0.0, "weight_overtaking": 0.0},  # head-on
        {"weight_head_on": 0.0, "weight_overtaking": 0.0},  # crossing
    ],
)
def test_the_filter_keeps_ships_sailing_straight_at_each_other_apart(weights):
    """PID ships steer straight for their goals through the meeting point: without the
    filter nearly every episode is a collision, with it none."""
    fixed = {"radius_jitter": 0.0, "bow_crossing_prob": 0.0, **weights}
    outcomes = []
    for safety in (False, True):
        base = ShipCollisionEnv(32, seed=3, **fixed)
        env = TransformedEnv(base)
        if safety:
            L = base.params.L
            env.append_transform(RudderSafetyFilter(2 * L, L, 40.0, L))
        td = env.rollout(base.max_steps, PIDPolicy(base), break_when_any_done=False)
        outcomes.append(td["next", *INFO, "collided"][..., 0].any(-1).float().mean().item())
        if safety:
            assert 0.0 < env.transform[-1].override_share < 0.5
    unfiltered, filtered = outcomes
    assert unfiltered >= 0.9
    assert filtered == 0.0


def test_the_filter_counts_the_ship_steps_of_each_envs_first_episode():
    """Evaluation scores each env's first episode; an env done early plays on after its
    automatic reset until the last one ends, uncounted."""
    base = ShipCollisionEnv(16, seed=5)
    env = TransformedEnv(base)
    L = base.params.L
    env.append_transform(RudderSafetyFilter(2 * L, L, 40.0, L))
    td = env.rollout(
        base.max_steps, PIDPolicy(base), break_when_any_done=False, break_when_all_done=True
    )
    done = td["next", "done"][..., 0]  # [E, T]
    lengths = done.float().argmax(-1) + 1  # steps up to each env's first done
    assert int(lengths.min()) < done.shape[-1]  # some env played on: the case this checks
    assert env.transform[-1].ship_steps == int(lengths.sum()) * base.n_ships
