"""ShipNavigationEnv: specs, partial resets, seeding, messages, rewards, bad input."""

import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs, step_mdp

from marine_rl.algos.pid import PIDPolicy
from marine_rl.config.scenario import NavigationConfig
from marine_rl.dynamics.mmg import DELTA, PSI, R, U, V, X, Y
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.errors import ConfigError

SHIPS = ("ships", "observation")
MSG_IN = ("ships", "message_in")


class RandomPolicy:
    """Uniform actions in [-1, 1] from its own generator (reproducible, independent of the env)."""

    def __init__(self, env, seed: int):
        self.g = torch.Generator().manual_seed(seed)
        self.specs = {key: env.full_action_spec[key] for key in env.action_keys}

    def __call__(self, td):
        for key, spec in self.specs.items():
            u = torch.rand(spec.shape, generator=self.g, dtype=spec.dtype)
            td.set(key, 2 * u - 1)
        return td


def first_done(td) -> torch.Tensor:
    """Index of each env's first done step in a rollout ``[B, T]``."""
    done = td["next", "done"].squeeze(-1)
    assert bool(done.any(-1).all())
    return done.to(torch.uint8).argmax(-1)


# ---- specs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("num_envs", [1, 64])
@pytest.mark.parametrize("n_ships", [1, 2])
def test_check_env_specs(n_ships, num_envs, binary):
    env = ShipNavigationEnv(num_envs, n_ships=n_ships, binary_messages=binary, seed=0)
    check_env_specs(env, seed=0)
    assert env.reset_keys == ["_reset"]
    assert set(env.group_sizes) == {"speaker", "ships"}
    k = 2 if n_ships == 1 else 2 * n_ships
    assert env.full_action_spec["speaker", "action"].shape == (num_envs, 1, k)
    assert env.full_action_spec["ships", "action"].shape == (num_envs, n_ships, 2)
    assert env.full_observation_spec[MSG_IN].shape == (num_envs, n_ships, k)
    obs_dim = 5 + 2 * 3 + (n_ships if n_ships > 1 else 0)
    assert env.full_observation_spec[SHIPS].shape == (num_envs, n_ships, obs_dim)
    assert env.full_observation_spec["speaker", "observation"].shape == (num_envs, 1, 3 * n_ships)


def test_float64_smoke():
    env = ShipNavigationEnv(8, n_ships=2, dtype=torch.float64, seed=0)
    check_env_specs(env, seed=0)
    td = env.rollout(25, PIDPolicy(env), break_when_any_done=False)
    for key in (SHIPS, MSG_IN, ("next", "ships", "reward"), ("next", "state")):
        assert td[key].dtype == torch.float64
        assert bool(torch.isfinite(td[key]).all())
    assert env.ship_state.dtype == torch.float64


def test_observation_layout_and_speaker_one_hot():
    env = ShipNavigationEnv(16, n_ships=2, seed=3)
    td = env.reset()
    obs = td[SHIPS]
    s = env.ship_state
    U0 = env.cruise_speed
    assert U0 == env.params.cruise_speed == pytest.approx(1.179)
    # [u/U0, v/U0, β/π, δ/δmax, r·L/U0, θ_1..θ_M / π, d_1..d_M / D_max, one-hot index]
    layout = env.observation_layout
    assert [(name, sl.start, sl.stop) for name, sl in layout.items()] == [
        ("u", 0, 1),
        ("v", 1, 2),
        ("beta", 2, 3),
        ("delta", 3, 4),
        ("r", 4, 5),
        ("bearing", 5, 8),
        ("distance", 8, 11),
        ("ship_index", 11, 13),
    ]
    assert env.ship_obs_dim == obs.shape[-1] == 13
    torch.testing.assert_close(obs[..., 0], s[..., U] / U0)
    torch.testing.assert_close(obs[..., 1], s[..., V] / U0)
    torch.testing.assert_close(obs[..., 3], s[..., DELTA] / env.params.delta_max)
    torch.testing.assert_close(obs[..., 4], s[..., R] * env.params.L / U0)
    rel = env.landmarks.unsqueeze(1) - s[..., None, X : Y + 1]
    torch.testing.assert_close(obs[..., 8:11] * 50.0, torch.linalg.vector_norm(rel, dim=-1))
    assert bool((obs[..., 5:8].abs() <= 1).all())
    torch.testing.assert_close(obs[..., 11:], torch.eye(2).expand(16, 2, 2))
    onehot = td["speaker", "observation"].reshape(16, 2, 3)
    assert torch.equal(onehot.argmax(-1), env.target)
    assert torch.equal(onehot.sum(-1), torch.ones(16, 2))
    info_dist = td["ships", "info", "distance"]
    target_dist = torch.linalg.vector_norm(rel, dim=-1).gather(-1, env.target.unsqueeze(-1))
    torch.testing.assert_close(info_dist, target_dist.squeeze(-1))


def test_landmark_geometry_defaults():
    cfg = NavigationConfig()
    env = ShipNavigationEnv(2000, seed=1)
    env.reset()
    lm = env.landmarks  # [B, M, 2]
    dist = torch.linalg.vector_norm(lm, dim=-1)
    bearing = torch.atan2(lm[..., 1], lm[..., 0])
    assert bool((dist >= cfg.landmark_distance_min - 1e-4).all())
    assert bool((dist <= cfg.landmark_distance_max + 1e-4).all())
    assert bool((bearing.abs() <= math.radians(cfg.sector_deg) / 2 + 1e-6).all())
    gaps = torch.cdist(lm, lm) + torch.eye(3) * 1e9
    assert bool((gaps.flatten(-2).amin(-1) >= cfg.min_separation).all())
    s = env.ship_state
    torch.testing.assert_close(s[..., U], torch.full((2000, 1), cfg.start_speed))
    assert bool((s[..., PSI].abs() <= math.radians(cfg.heading_jitter_deg) + 1e-6).all())


# ---- partial resets ------------------------------------------------------------------------------
@pytest.mark.parametrize("n_ships", [1, 2])
def test_partial_reset_changes_only_reset_envs(n_ships):
    B = 8
    env = ShipNavigationEnv(B, n_ships=n_ships, seed=5)
    twin = ShipNavigationEnv(B, n_ships=n_ships, seed=5)
    pol = RandomPolicy(env, 0)
    td, td_twin = env.reset(), twin.reset()
    for _ in range(4):
        pol(td)
        td_twin.update(td.select(*env.action_keys))
        td, td_twin = step_mdp(env.step(td)), step_mdp(twin.step(td_twin))
    assert bool((td[MSG_IN] != 0).any())
    before = td.clone()
    state, landmarks, target = env.ship_state.clone(), env.landmarks.clone(), env.target.clone()

    mask = torch.tensor([True, False, False, True, False, True, False, False])
    keep = ~mask
    out = env.reset(td.clone().set("_reset", mask.unsqueeze(-1)))

    for key in (SHIPS, MSG_IN, ("speaker", "observation"), "state"):
        assert torch.equal(out[key][keep], before[key][keep]), key
    assert torch.equal(env.ship_state[keep], state[keep])
    assert torch.equal(env.landmarks[keep], landmarks[keep])
    assert torch.equal(env.target[keep], target[keep])
    assert torch.equal(env.step_count, torch.where(mask, 0, 4))
    # the reset envs are fresh
    assert bool((out[MSG_IN][mask] == 0).all())
    assert not bool(out["done"].any())
    s = env.ship_state[mask]
    cfg = env.cfg
    assert bool((s[..., X] == 0).all())
    offsets = (torch.arange(n_ships) - (n_ships - 1) / 2) * cfg.ship_spacing
    torch.testing.assert_close(s[..., Y], offsets.expand_as(s[..., Y]))
    torch.testing.assert_close(s[..., U], torch.full_like(s[..., U], cfg.start_speed))
    assert bool((s[..., [V, R, DELTA]] == 0).all())
    assert not bool(env.reached[mask].any())
    assert not torch.equal(env.landmarks[mask], landmarks[mask])

    # the envs that were not reset go on exactly as in a twin that was never reset
    td = out
    for _ in range(3):
        pol(td)
        td_twin.update(td.select(*env.action_keys))
        td, td_twin = env.step(td), twin.step(td_twin)
        for key in (("next", *SHIPS), ("next", "ships", "reward"), ("next", "done")):
            assert torch.equal(td[key][keep], td_twin[key][keep]), key
        td, td_twin = step_mdp(td), step_mdp(td_twin)
    assert torch.equal(env.step_count, torch.where(mask, 3, 7))


# ---- seeding -------------------------------------------------------------------------------------
def test_same_seed_same_rollout_different_seed_differs():
    env = ShipNavigationEnv(16, n_ships=2, seed=123)

    def roll(env, seed):
        env.set_seed(seed)
        return env.rollout(8, RandomPolicy(env, 0), break_when_any_done=False)

    a, b, c = roll(env, 7), roll(env, 7), roll(env, 8)
    assert bool((a == b).all())
    assert not torch.equal(a[SHIPS], c[SHIPS])
    assert not torch.equal(a["speaker", "observation"], c["speaker", "observation"])
    # a fresh env constructed with the seed gives the same rollout
    fresh = ShipNavigationEnv(16, n_ships=2, seed=7)
    d = fresh.rollout(8, RandomPolicy(fresh, 0), break_when_any_done=False)
    assert bool((a == d).all())


# ---- messages ------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [False, True])
def test_message_sent_at_t_is_received_at_t_plus_1(binary):
    B, n = 4, 2
    env = ShipNavigationEnv(B, n_ships=n, binary_messages=binary, seed=0)
    k = env.message_dim
    td = env.reset()
    assert torch.equal(td[MSG_IN], torch.zeros(B, n, k))
    g = torch.Generator().manual_seed(0)
    for _ in range(4):
        msg = torch.rand(B, 1, k, generator=g) * 2 - 1
        td["speaker", "action"] = msg
        td["ships", "action"] = torch.zeros(B, n, 2)
        td = env.step(td)
        expected = (msg > 0).float() if binary else msg
        # every ship hears the speaker's message of this step in the next observation
        assert torch.equal(td["next", *MSG_IN], expected.expand(B, n, k))
        assert not torch.equal(td[MSG_IN], td["next", *MSG_IN])
        td = step_mdp(td)
    # zeros again after a reset (full and partial)
    mask = torch.tensor([False, True, False, True])
    out = env.reset(td.clone().set("_reset", mask.unsqueeze(-1)))
    assert bool((out[MSG_IN][mask] == 0).all())
    assert torch.equal(out[MSG_IN][~mask], td[MSG_IN][~mask])


# ---- reward and termination ----------------------------------------------------------------------
def test_team_reward_equal_for_all_agents_and_matches_formula():
    env = ShipNavigationEnv(32, n_ships=2, seed=2)
    cfg = env.cfg
    td = env.rollout(25, PIDPolicy(env), break_when_any_done=False)
    nxt = td["next"]
    team = nxt["speaker", "reward"]  # [B, T, 1, 1]
    assert torch.equal(nxt["ships", "reward"], team.expand_as(nxt["ships", "reward"]))
    reached, dist = nxt["ships", "info", "reached"], nxt["ships", "info", "distance"]
    before = td["ships", "info", "reached"]  # reached at the start of the step
    per_ship = torch.where(reached, cfg.r_goal, cfg.lambda_goal * dist)
    expected = torch.where(before, 0.0, per_ship).sum(-1)  # the bonus once, then nothing
    torch.testing.assert_close(team[..., 0, 0], expected)
    # termination = every ship has reached its target; done = terminated | truncated
    assert torch.equal(nxt["terminated"].squeeze(-1), reached.all(-1))
    assert torch.equal(nxt["done"], nxt["terminated"] | nxt["truncated"])
    assert bool(reached.any())


def test_single_ship_reward_goal_or_distance_and_truncation():
    env = ShipNavigationEnv(64, seed=4)
    cfg = env.cfg
    td = env.rollout(25, PIDPolicy(env), break_when_any_done=False, break_when_all_done=True)
    first = first_done(td)
    rows = torch.arange(64)
    r = td["next", "ships", "reward"][..., 0, 0]
    dist = td["next", "ships", "info", "distance"][..., 0]
    term = td["next", "terminated"][..., 0]
    for i in range(64):
        f = int(first[i])
        if term[i, f]:
            assert r[i, f] == cfg.r_goal
            assert dist[i, f] < cfg.goal_radius
        torch.testing.assert_close(r[i, :f], cfg.lambda_goal * dist[i, :f])
        assert bool((r[i, :f] < 0).all())
    assert bool(term[rows, first].float().mean() > 0.9)

    # ships that cannot reach a landmark are truncated after max_steps, never terminated
    env = ShipNavigationEnv(64, landmark_distance_min=80.0, landmark_distance_max=100.0, seed=0)
    td = env.reset()
    for t in range(cfg.max_steps):
        td["speaker", "action"] = torch.zeros(64, 1, 2)
        td["ships", "action"] = torch.tensor([-1.0, 1.0]).expand(64, 1, 2)  # stop, hard over
        td = env.step(td)
        done = td["next", "done"]
        assert bool(done.all()) == (t == cfg.max_steps - 1)
        td = step_mdp(td)
    assert bool(td["truncated"].all()) and not bool(td["terminated"].any())


# ---- bad input -----------------------------------------------------------------------------------
def test_nan_action_raises_and_leaves_state_unchanged():
    env = ShipNavigationEnv(4, n_ships=2, seed=0)
    td = env.reset()
    RandomPolicy(env, 0)(td)
    td = step_mdp(env.step(td))
    state, msg, count = env.ship_state.clone(), env.message_in.clone(), env.step_count.clone()
    for group, bad in (("speaker", math.nan), ("ships", math.nan), ("ships", math.inf)):
        step = RandomPolicy(env, 1)(td.clone())
        step[group, "action"][1, 0, 0] = bad
        with pytest.raises(ValueError, match=group):
            env.step(step)
        assert torch.equal(env.ship_state, state)
        assert torch.equal(env.message_in, msg)
        assert torch.equal(env.step_count, count)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_ships": 0}, "n_ships"),
        ({"n_ships": -1}, "n_ships"),
        ({"n_ships": 1.5}, "n_ships"),
        ({"n_landmarks": 0}, "n_landmarks"),
        ({"message_dim": 0}, "message_dim"),
        ({"num_envs": 0}, "num_envs"),
        ({"goal_radius": 0.0}, "goal_radius"),
        ({"lambda_goal": 0.5}, "lambda_goal"),
        ({"landmark_distance_min": 60.0}, "landmark_distance_max"),
        ({"control_dt": 0.0}, "control_dt"),
        ({"max_steps": 0}, "max_steps"),
    ],
)
def test_bad_config_raises_config_error_naming_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"\b{field}\b") as err:
        ShipNavigationEnv(**kwargs)
    assert "\n" not in str(err.value)
