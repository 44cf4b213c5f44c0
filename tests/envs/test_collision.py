"""ShipCollisionEnv: specs, partial resets, seeding, message routing, rewards, non-cooperative
mode, bad input."""

import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs, step_mdp

from marine_rl.algos.pid import PIDPolicy
from marine_rl.dynamics.mmg import DELTA, PSI, N, R, U, V
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.errors import ConfigError
from marine_rl.experiment.evaluate_run import _with_scenario
from marine_rl.maritime.colregs import Encounter, wrap_to_pi

OBS_DIM = 11  # the ship observation's width (env.ship_obs_dim)
SHIPS = ("ships", "observation")
MSG_IN = ("ships", "message_in")
ACTION = ("ships", "action")
INFO = ("ships", "info")
HEAD_ON_ONLY = {
    "weight_crossing": 0.0,
    "weight_overtaking": 0.0,
    "radius_jitter": 0.0,
    "bow_crossing_prob": 0.0,
}


def random_actions(env, g: torch.Generator) -> torch.Tensor:
    spec = env.full_action_spec[ACTION]
    return 2 * torch.rand(spec.shape, generator=g, dtype=spec.dtype) - 1


class RandomPolicy:
    def __init__(self, env, seed: int):
        self.env, self.g = env, torch.Generator().manual_seed(seed)

    def __call__(self, td):
        return td.set(ACTION, random_actions(self.env, self.g))


def first_done(td) -> torch.Tensor:
    done = td["next", "done"].squeeze(-1)
    assert bool(done.any(-1).all())
    return done.to(torch.uint8).argmax(-1)


# ---- specs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("num_envs", [1, 64])
@pytest.mark.parametrize("n_ships", [2, 3])
def test_check_env_specs(n_ships, num_envs, binary):
    env = ShipCollisionEnv(num_envs, n_ships=n_ships, binary_messages=binary, seed=0)
    check_env_specs(env, seed=0)
    assert env.ship_obs_dim == OBS_DIM
    assert env.reset_keys == ["_reset"]
    assert env.full_action_spec[ACTION].shape == (num_envs, n_ships, 2 + 3)
    assert env.full_observation_spec[SHIPS].shape == (num_envs, n_ships, OBS_DIM)
    assert env.full_observation_spec[MSG_IN].shape == (num_envs, n_ships, (n_ships - 1) * 3)
    assert env.full_observation_spec["state"].shape == (num_envs, n_ships * OBS_DIM)


def test_float64_smoke():
    env = ShipCollisionEnv(8, n_ships=3, dtype=torch.float64, seed=0)
    check_env_specs(env, seed=0)
    td = env.rollout(20, PIDPolicy(env), break_when_any_done=False)
    for key in (SHIPS, MSG_IN, ("next", "ships", "reward"), ("next", "state")):
        assert td[key].dtype == torch.float64
        assert bool(torch.isfinite(td[key]).all())


def test_observation_layout():
    env = ShipCollisionEnv(16, seed=3)
    td = env.reset()
    obs, s, r2 = td[SHIPS], env.ship_state, env.encounter_cfg.r2
    # [δ/δmax, β/π, sin ψ, cos ψ, x/R2, y/R2, d/R2, θ/π, u/U0, v/U0, r·L/U0]
    layout = env.observation_layout
    assert list(layout) == [
        "delta",
        "beta",
        "sin_psi",
        "cos_psi",
        "x",
        "y",
        "goal_distance",
        "goal_bearing",
        "u",
        "v",
        "r",
    ]
    assert [sl.start for sl in layout.values()] == list(range(OBS_DIM))
    assert layout["goal_bearing"] == slice(7, 8) and layout["u"] == slice(8, 9)
    U0 = env.cruise_speed
    assert U0 == env.params.cruise_speed == pytest.approx(1.179)
    assert env.encounter_cfg.speed == U0  # speed None: the sampler gets the cruise speed
    assert ShipCollisionEnv(1, speed=0.8).encounter_cfg.speed == 0.8
    torch.testing.assert_close(obs[..., 8], s[..., U] / U0)
    torch.testing.assert_close(obs[..., 9], s[..., V] / U0)
    torch.testing.assert_close(obs[..., 10], s[..., R] * env.params.L / U0)
    torch.testing.assert_close(obs[..., 0], s[..., DELTA] / env.params.delta_max)
    torch.testing.assert_close(obs[..., 4:6] * r2, td[INFO]["position"])
    d = torch.linalg.vector_norm(env.goal - td[INFO]["position"], dim=-1)
    torch.testing.assert_close(obs[..., 6] * r2, d)
    # start: heading for P, so the goal (beyond P on the course) is nearly dead ahead
    assert bool((obs[..., 7].abs() < 2.0 / 180).all())
    assert bool(((obs[..., 2] ** 2 + obs[..., 3] ** 2 - 1).abs() < 1e-5).all())
    start_r = torch.linalg.vector_norm(td[INFO]["position"], dim=-1)
    cfg = env.encounter_cfg
    assert bool(((start_r >= cfg.r1 - 1e-3) & (start_r <= cfg.r2 + 1e-3)).all())


@pytest.mark.parametrize("kwargs", [{"n_ships": 2}, {"n_ships": 6, "fleet_sizes": [2, 4, 6]}])
def test_geometry_scale_scales_each_episode_about_the_meeting_point(kwargs):
    """With geometry_scale_max = 2 every episode is the default sampler's, scaled about P by
    one factor in [1, 2] per env: start radii and goal distances × s, headings unchanged."""
    B = 256
    base = ShipCollisionEnv(B, seed=11, **kwargs)
    wide = ShipCollisionEnv(B, seed=11, geometry_scale_max=2.0, **kwargs)
    base.reset(), wide.reset()
    p0, p1 = base.ship_state[..., :2], wide.ship_state[..., :2]
    torch.testing.assert_close(wide.ship_state[..., PSI], base.ship_state[..., PSI])
    r0, r1 = (torch.linalg.vector_norm(p, dim=-1) for p in (p0, p1))
    present = r0 < 1e4  # absent ships of a mixed fleet sail far away
    s = (r1 / r0).where(present, math.nan)
    per_env = s.nanmean(-1, keepdim=True)
    torch.testing.assert_close(s[present], per_env.expand_as(s)[present])  # one factor per env
    assert float(per_env.min()) >= 1.0 and float(per_env.max()) <= 2.0
    assert float(per_env.min()) < 1.1 and float(per_env.max()) > 1.9  # the range is covered
    torch.testing.assert_close(wide.goal[present], (base.goal * per_env[..., None])[present])


@pytest.mark.parametrize("kwargs", [{"n_ships": 4}, {"n_ships": 6, "fleet_sizes": [2, 4, 6]}])
def test_ring_slow_prob_makes_ring_targets_slow_and_nearer_p_on_the_same_bearing(kwargs):
    """scenario.ring_slow_prob: in ring episodes each ship but the first is, with that
    probability (a binomial share within 4 sigma), the default sampler's ship with speed and
    revolutions x rho in [rho_min, rho_max] and its start rho times as far from P, its goal
    still goal_distance beyond P; every other ship, and two-ship episodes, unchanged."""
    p, B = 0.4, 1000
    base = ShipCollisionEnv(B, seed=3, **kwargs)
    slow = ShipCollisionEnv(B, seed=3, ring_slow_prob=p, **kwargs)
    base.reset(), slow.reset()
    s0, s1 = base.ship_state, slow.ship_state
    rho = slow.rev_limit / base.rev_limit
    ring = (s0[..., :2].norm(dim=-1) < 1e4).sum(-1, keepdim=True) > 2  # absent ships sail far
    changed = rho < 1.0
    assert not bool(changed[:, 0].any()) and not bool((changed & ~ring).any())
    targets = ring.expand_as(changed)[:, 1:] & (s0[:, 1:, :2].norm(dim=-1) < 1e4)
    share, m = float(changed[:, 1:][targets].float().mean()), int(targets.sum())
    assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / m)
    cfg = slow.encounter_cfg
    r = rho[changed]
    assert float(r.min()) >= cfg.overtaken_speed_ratio_min - 1e-6
    assert float(r.max()) <= cfg.overtaken_speed_ratio_max + 1e-6
    torch.testing.assert_close(s1[..., PSI], s0[..., PSI])
    torch.testing.assert_close(s1[..., U], s0[..., U] * rho)
    torch.testing.assert_close(s1[..., :2], s0[..., :2] * rho.unsqueeze(-1))
    psi = s0[..., PSI]
    beyond = cfg.goal_distance * torch.stack((torch.cos(psi), torch.sin(psi)), -1)
    torch.testing.assert_close(slow.goal, (base.goal - beyond) * rho.unsqueeze(-1) + beyond)
    with pytest.raises(ConfigError, match=r"ring_slow_prob=0\.4 acts on rings .*n_ships >= 3"):
        ShipCollisionEnv(4, n_ships=2, ring_slow_prob=p)
    # a file's two-ship cases leave the sampler unused: a ring-trained policy still plays them
    ShipCollisionEnv(4, n_ships=2, ring_slow_prob=p, file="imazu")
    # and evaluating it at two ships drops the ring option with the mix
    trained = {"name": "collision", "n_ships": 6, "fleet_sizes": [2, 6], "ring_slow_prob": p}
    two = _with_scenario({"scenario": trained}, {"n_ships": 2})["scenario"]
    assert (two["n_ships"], two["fleet_sizes"], two["ring_slow_prob"]) == (2, None, 0.0)


@pytest.mark.parametrize("kwargs", [{"n_ships": 4}, {"n_ships": 6, "fleet_sizes": [2, 4, 6]}])
def test_ring_overtaking_prob_puts_ship_1_slow_ahead_of_the_first_on_its_course(kwargs):
    """scenario.ring_overtaking_prob: in that share of the ring episodes (binomial, 4 sigma)
    ship 1 sails ahead of the first ship on its course (within overtaking_course_jitter_deg,
    about P), slow by rho in [rho_min, rho_max] and rho times as far from P, so that both
    straight courses reach P together; its goal rho * goal_distance beyond P and the first
    ship's overtaking_goal_gap beyond that; every other ship and episode unchanged."""
    p, B, gap = 0.5, 1000, 21.0
    base = ShipCollisionEnv(B, seed=3, overtaking_goal_gap=gap, **kwargs)
    ahead = ShipCollisionEnv(B, seed=3, overtaking_goal_gap=gap, ring_overtaking_prob=p, **kwargs)
    base.reset(), ahead.reset()
    s0, s1 = base.ship_state, ahead.ship_state
    ring = (s0[..., :2].norm(dim=-1) < 1e4).sum(-1) > 2  # absent ships sail far
    rho = ahead.rev_limit[:, 1] / base.rev_limit[:, 1]
    moved = rho < 1.0
    assert not bool((moved & ~ring).any())
    share, m = float(moved[ring].float().mean()), int(ring.sum())
    assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / m)
    cfg = ahead.encounter_cfg
    assert float(rho[moved].min()) >= cfg.overtaken_speed_ratio_min - 1e-6
    assert float(rho[moved].max()) <= cfg.overtaken_speed_ratio_max + 1e-6
    torch.testing.assert_close(s1[~moved], s0[~moved])
    torch.testing.assert_close(s1[:, 2:], s0[:, 2:])
    first, second = s1[moved, 0], s1[moved, 1]
    r0, r1 = first[:, :2].norm(dim=-1), second[:, :2].norm(dim=-1)
    torch.testing.assert_close(r1, rho[moved] * r0)
    turn = torch.atan2(second[:, 1], second[:, 0]) - torch.atan2(first[:, 1], first[:, 0])
    turn = torch.remainder(turn + math.pi, 2 * math.pi) - math.pi  # bearing about P
    jitter = math.radians(cfg.overtaking_course_jitter_deg)
    assert float(turn.abs().max()) <= jitter + 1e-5 and float(turn.abs().max()) > 0.8 * jitter
    heading_turn = torch.remainder(second[:, PSI] - first[:, PSI] + math.pi, 2 * math.pi) - math.pi
    torch.testing.assert_close(heading_turn, turn, atol=1e-5, rtol=0)
    torch.testing.assert_close(second[:, U], first[:, U] * rho[moved])
    beyond0 = (ahead.goal[moved, 0] - first[:, :2]).norm(dim=-1) - r0  # past P [m]
    beyond1 = (ahead.goal[moved, 1] - second[:, :2]).norm(dim=-1) - r1
    torch.testing.assert_close(beyond1, rho[moved] * cfg.goal_distance)
    torch.testing.assert_close(beyond0, (beyond1 + gap).clamp(min=cfg.goal_distance))
    with pytest.raises(ConfigError, match=r"ring_overtaking_prob=0\.5 acts on rings"):
        ShipCollisionEnv(4, n_ships=2, ring_overtaking_prob=p)
    trained = {"name": "collision", "n_ships": 6, "ring_overtaking_prob": p}  # scored at N = 2
    assert (
        _with_scenario({"scenario": trained}, {"n_ships": 2})["scenario"]["ring_overtaking_prob"]
        == 0
    )


WIDENED = {
    "ring_bearings": "random",
    "ring_min_gap_deg": 8.0,
    "ring_slow_prob": 0.5,
    "ring_overtaking_prob": 0.5,
    "geometry_scale_max": 2.4,
    "hold_prob": 0.5,
    "hold_scope": "episode",
}


def _reset_on(env, uniforms: torch.Tensor):
    """``env`` reset with ``uniforms [draws, B]`` for its episodes (in place of its generator's)."""
    env._rand = lambda *shape: uniforms[: shape[0]]
    env.reset()
    return {
        "state": env.ship_state.clone(),
        "goal": env.goal.clone(),
        "rev_limit": env.rev_limit.clone(),
        "scripted": env.scripted.clone(),
        "talks": env.talks.clone(),
    }


@pytest.mark.parametrize("kwargs", [{"n_ships": 4}, {"n_ships": 6, "fleet_sizes": [2, 4, 6]}])
def test_plain_prob_draws_that_share_of_the_episodes_from_the_default_sampler(kwargs):
    """scenario.plain_prob: the first uniform of an episode below p makes it exactly the
    default sampler's episode (even bearings, scale 1, all learned and at speed) from the same
    sampler uniforms; above p, exactly the widened sampler's; at p = 0 no uniform is drawn."""
    B, p = 400, 0.3
    g = torch.Generator().manual_seed(5)
    plain_env = ShipCollisionEnv(B, seed=0, plain_prob=p, **WIDENED, **kwargs)
    widened_env = ShipCollisionEnv(B, seed=0, **WIDENED, **kwargs)
    default_env = ShipCollisionEnv(B, seed=0, **kwargs)
    first = torch.rand(1, B, generator=g)
    rest = torch.rand(64, B, generator=g)  # the sampler's, then the widening options'
    mixed = _reset_on(plain_env, torch.cat((first, rest)))
    widened = _reset_on(widened_env, rest)
    default = _reset_on(default_env, rest)
    plain = first[0] < p
    assert 0 < int(plain.sum()) < B
    for key, value in mixed.items():
        torch.testing.assert_close(value[plain], default[key][plain], msg=key)
        torch.testing.assert_close(value[~plain], widened[key][~plain], msg=key)
    # the widened episodes differ from the default ones (slow, scaled, holding, random bearings)
    assert not torch.allclose(widened["state"][~plain], default["state"][~plain])
    assert bool((widened["scripted"][~plain] == 1).any())
    assert not bool((default["scripted"] == 1).any())
    with pytest.raises(ConfigError, match=r"scenario\.plain_prob=1\.5 is out of range"):
        ShipCollisionEnv(B, plain_prob=1.5, **kwargs)


# ---- partial resets ------------------------------------------------------------------------------
@pytest.mark.parametrize("n_ships", [2, 3])
def test_partial_reset_changes_only_reset_envs(n_ships):
    B = 8
    env = ShipCollisionEnv(B, n_ships=n_ships, seed=5)
    twin = ShipCollisionEnv(B, n_ships=n_ships, seed=5)
    g = torch.Generator().manual_seed(0)
    td, td_twin = env.reset(), twin.reset()
    for _ in range(4):
        a = random_actions(env, g)
        td[ACTION], td_twin[ACTION] = a, a.clone()
        td, td_twin = step_mdp(env.step(td)), step_mdp(twin.step(td_twin))
    assert bool((td[MSG_IN] != 0).any())
    before, state, goal = td.clone(), env.ship_state.clone(), env.goal.clone()

    mask = torch.tensor([False, True, True, False, False, False, True, False])
    keep = ~mask
    out = env.reset(td.clone().set("_reset", mask.unsqueeze(-1)))
    for key in (SHIPS, MSG_IN, "state", *((*INFO, k) for k in before[INFO].keys())):
        assert torch.equal(out[key][keep], before[key][keep]), key
    assert torch.equal(env.ship_state[keep], state[keep])
    assert torch.equal(env.goal[keep], goal[keep])
    assert torch.equal(env.step_count, torch.where(mask, 0, 4))
    # fresh episodes where reset
    assert bool((out[MSG_IN][mask] == 0).all())
    assert not bool(out["done"].any())
    s = env.ship_state[mask]
    assert bool((s[..., [V, R, DELTA]] == 0).all()) and bool((s[..., U] > 0).all())
    assert not bool(out[INFO]["reached"][mask].any())
    assert not bool(out[INFO]["collided"][mask].any())
    assert not torch.equal(env.goal[mask], goal[mask])

    # the envs that were not reset go on exactly as in a twin that was never reset
    td = out
    for _ in range(3):
        a = random_actions(env, g)
        td[ACTION], td_twin[ACTION] = a, a.clone()
        td, td_twin = env.step(td), twin.step(td_twin)
        for key in (("next", *SHIPS), ("next", *MSG_IN), ("next", "ships", "reward")):
            assert torch.equal(td[key][keep], td_twin[key][keep]), key
        for key in ("encounter", "role", "give_way", "min_separation"):
            assert torch.equal(td["next", *INFO, key][keep], td_twin["next", *INFO, key][keep])
        td, td_twin = step_mdp(td), step_mdp(td_twin)
    assert torch.equal(env.step_count, torch.where(mask, 3, 7))


# ---- seeding -------------------------------------------------------------------------------------
def test_same_seed_same_rollout_different_seed_differs():
    env = ShipCollisionEnv(16, n_ships=2, seed=99)

    def roll(seed, policy):
        env.set_seed(seed)
        return env.rollout(10, policy, break_when_any_done=False)

    a, b = roll(3, RandomPolicy(env, 0)), roll(3, RandomPolicy(env, 0))
    c = roll(4, RandomPolicy(env, 0))
    assert bool((a == b).all())
    assert not torch.equal(a[SHIPS], c[SHIPS])
    pid = PIDPolicy(env)
    p1, p2, p3 = roll(5, pid), roll(5, pid), roll(6, pid)
    assert bool((p1 == p2).all())
    assert not torch.equal(p1[SHIPS], p3[SHIPS])


# ---- messages ------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("n_ships", [2, 3])
def test_messages_delayed_one_step_and_heard_in_index_order(n_ships, binary):
    B, k = 4, 3
    env = ShipCollisionEnv(B, n_ships=n_ships, binary_messages=binary, seed=0)
    td = env.reset()
    assert torch.equal(td[MSG_IN], torch.zeros(B, n_ships, (n_ships - 1) * k))
    g = torch.Generator().manual_seed(1)
    for _ in range(3):
        msg = 2 * torch.rand(B, n_ships, k, generator=g) - 1
        td[ACTION] = torch.cat((torch.zeros(B, n_ships, 2), msg), dim=-1)
        td = env.step(td)
        sent = (msg > 0).float() if binary else msg
        heard = td["next", *MSG_IN]
        for i in range(n_ships):
            others = [j for j in range(n_ships) if j != i]
            assert torch.equal(heard[:, i], sent[:, others].reshape(B, -1)), (i, others)
        td = step_mdp(td)
        assert torch.equal(td[MSG_IN], heard)
    mask = torch.tensor([True, False, False, True])
    out = env.reset(td.clone().set("_reset", mask.unsqueeze(-1)))
    assert bool((out[MSG_IN][mask] == 0).all())
    assert torch.equal(out[MSG_IN][~mask], td[MSG_IN][~mask])


# ---- reward and termination ----------------------------------------------------------------------
@pytest.mark.parametrize("end_on_collision", [True, False])
def test_forced_head_on_collision_penalty_and_termination(end_on_collision):
    B = 16
    env = ShipCollisionEnv(
        B, seed=1, r_colregs=0.0, end_on_collision=end_on_collision, **HEAD_ON_ONLY
    )
    cfg = env.cfg
    td = env.rollout(40, PIDPolicy(env), break_when_any_done=False, break_when_all_done=True)
    assert bool((td[INFO]["encounter"][:, 0, 0, 1] == int(Encounter.HEAD_ON)).all())
    nxt = td["next"]
    collided = nxt[INFO]["collided"][..., 0]  # [B, T]
    assert bool(collided.any(-1).all()), "PID sailing straight head-on must collide"
    hit = collided.to(torch.uint8).argmax(-1)  # first step with a collision
    rows = torch.arange(B)
    dist, reached = nxt[INFO]["distance"], nxt[INFO]["reached"]
    before = td[INFO]["reached"]
    r_goal = torch.where(before, 0.0, torch.where(reached, cfg.r_goal, cfg.lambda_goal * dist))
    r_goal = r_goal.sum(-1)  # [B, T]
    team = nxt["ships", "reward"][..., 0, 0]
    assert torch.equal(nxt["ships", "reward"], team[..., None, None].expand(-1, -1, 2, 1))
    # both ships are hit: −r_collision each, on top of the goal terms
    torch.testing.assert_close(team[rows, hit], r_goal[rows, hit] - 2 * cfg.r_collision)
    for i in range(B):
        h = int(hit[i])
        torch.testing.assert_close(team[i, :h], r_goal[i, :h])
    assert bool((nxt[INFO]["min_separation"][rows, hit, 0] < env.collision_distance).all())
    term = nxt["terminated"][..., 0]
    if end_on_collision:
        assert torch.equal(first_done(td), hit)
        assert bool(term[rows, hit].all())
    else:
        assert not bool(term[rows, hit].any())
        assert bool((first_done(td) > hit).all())


def test_team_reward_and_done_flags():
    env = ShipCollisionEnv(32, n_ships=3, seed=2)
    td = env.rollout(40, PIDPolicy(env), break_when_any_done=False)
    nxt = td["next"]
    rew = nxt["ships", "reward"]
    assert torch.equal(rew, rew[..., :1, :].expand_as(rew))
    reached, collided = nxt[INFO]["reached"], nxt[INFO]["collided"][..., 0]
    term = nxt["terminated"][..., 0]
    assert torch.equal(term, reached.all(-1) | collided)
    assert torch.equal(nxt["done"], nxt["terminated"] | nxt["truncated"])


def test_colregs_reward_for_give_way_turn():
    """±r_colregs per give-way ship in its risk window: + turning to starboard by more than
    ``turn_threshold_deg`` over the step, − otherwise."""
    B = 8
    env = ShipCollisionEnv(B, seed=4, r_collision=0.0, **HEAD_ON_ONLY)
    cfg = env.cfg
    td = env.reset()
    assert bool(td[INFO]["give_way"].all())  # head-on, inside the risk gate: both give way
    signs = []
    for rudder in (1.0, -1.0, -1.0, -1.0, 0.0):  # hard starboard, then hard port, then midships
        a = torch.zeros(B, 2, 5)
        a[..., 0], a[..., 1] = 1.0, rudder
        td[ACTION] = a
        give_way, psi0 = td[INFO]["give_way"], env.ship_state[..., PSI].clone()
        td = env.step(td)
        turned = wrap_to_pi(env.ship_state[..., PSI] - psi0)
        sign = torch.where(turned > math.radians(cfg.turn_threshold_deg), 1.0, -1.0)
        expected = cfg.r_colregs * (give_way * sign).sum(-1)
        goal_part = (cfg.lambda_goal * td["next", *INFO, "distance"]).sum(-1)
        torch.testing.assert_close(td["next", "ships", "reward"][:, 0, 0] - goal_part, expected)
        signs.append(int(sign[0, 0]))
        td = step_mdp(td)
    # the rudder needs about a step to swing over: starboard, starboard, then port
    assert signs[:3] == [1, 1, -1] and signs[3] == -1


# ---- non-cooperative mode ------------------------------------------------------------------------
def test_non_cooperative_stand_on_keeps_rudder_and_revolutions():
    B = 64
    env = ShipCollisionEnv(B, cooperative=False, seed=7)
    td = env.reset()
    stand_on = td[INFO]["stand_on"]
    assert torch.equal(stand_on.sum(-1), torch.ones(B, dtype=torch.long))  # one per pair
    head_on = td[INFO]["encounter"][:, 0, 1] == int(Encounter.HEAD_ON)
    assert bool(head_on.any()) and bool(stand_on[head_on, 1].all())  # head-on: ship 1
    n0 = env.ship_state[..., N].clone()
    torch.testing.assert_close(n0[stand_on], (env.n_cruise * env.rev_limit)[stand_on])
    g = torch.Generator().manual_seed(0)
    moved = torch.zeros(B, 2, dtype=torch.bool)
    for _ in range(12):
        td[ACTION] = random_actions(env, g)
        td = step_mdp(env.step(td))
        s = env.ship_state
        assert bool((s[..., DELTA][stand_on] == 0).all())
        assert bool((td[SHIPS][..., 0][stand_on] == 0).all())
        torch.testing.assert_close(s[..., N][stand_on], n0[stand_on])
        moved |= s[..., DELTA].abs() > math.radians(1.0)
    assert bool(moved[~stand_on].all())  # the give-way ship does steer
    # cooperative mode: every ship steers
    env = ShipCollisionEnv(B, cooperative=True, seed=7)
    td = env.reset()
    td[ACTION] = torch.tensor([1.0, 1.0, 0.0, 0.0, 0.0]).expand(B, 2, 5)
    env.step(td)
    assert bool((env.ship_state[..., DELTA] > 0).all())


# ---- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("where", [(0, 0, 0), (1, 1, 1), (2, 0, 4)])
def test_nan_action_raises_and_leaves_state_unchanged(where):
    env = ShipCollisionEnv(4, n_ships=3, seed=0)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    td[ACTION] = random_actions(env, g)
    td = step_mdp(env.step(td))
    state, msg, count = env.ship_state.clone(), env.message_in.clone(), env.step_count.clone()
    td[ACTION] = random_actions(env, g)
    td[ACTION][where] = math.nan  # physical part and message part
    with pytest.raises(ValueError, match="ships"):
        env.step(td)
    assert torch.equal(env.ship_state, state)
    assert torch.equal(env.message_in, msg)
    assert torch.equal(env.step_count, count)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_ships": 1}, "n_ships"),
        ({"n_ships": 0}, "n_ships"),
        ({"n_ships": 2.5}, "n_ships"),  # 2.0 is an integer: accepted as 2 (test below)
        ({"r1": 90.0, "r2": 50.0}, "r2"),
        ({"r1": 60.0, "r2": 60.0}, "r2"),
        ({"r1": -1.0}, "r1"),
        ({"weight_head_on": -1.0}, "weight_head_on"),
        ({"weight_crossing": -0.5}, "weight_crossing"),
        ({"weight_overtaking": -2.0}, "weight_overtaking"),
        (
            {"weight_head_on": 0.0, "weight_crossing": 0.0, "weight_overtaking": 0.0},
            "weight_head_on",
        ),
        ({"message_dim": 0}, "message_dim"),
        ({"collision_distance": 0.0}, "collision_distance"),
        ({"r_collision": -1.0}, "r_collision"),
        ({"num_envs": 0}, "num_envs"),
    ],
)
def test_bad_config_raises_config_error_naming_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"\b{field}\b") as err:
        ShipCollisionEnv(**kwargs)
    assert "\n" not in str(err.value)


def test_an_integer_valued_float_counts_as_an_integer():
    env = ShipCollisionEnv(2, n_ships=3.0, seed=0)
    assert env.n_ships == 3 and type(env.cfg.n_ships) is int
