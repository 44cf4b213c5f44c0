"""MAPPO / IPPO: updates on both scenarios, centralised vs independent critics, the
deterministic evaluation policy, a smoke training run and config validation."""

import json
from dataclasses import asdict

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marine_rl.algos import Algorithm, make_algo
from marine_rl.algos.mappo import MAPPO
from marine_rl.config.algo import MAPPOConfig
from marine_rl.config.registry import ALGORITHMS
from marine_rl.config.run import build_run_config
from marine_rl.config.schema import validate
from marine_rl.config.store import compose
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError
from marine_rl.resources import load_conf

SMALL = {"epochs": 2, "minibatch_size": 100}
T = 20  # steps per env of a test batch


def collect(env, policy, steps=None):
    """A ``[num_envs, T]`` batch sampled like the collector does (RANDOM, no grad)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        return env.rollout(
            steps or env.base_env.max_steps, policy, break_when_any_done=False, auto_reset=True
        )


def resolved(scenario: str, name: str):
    """The algorithm config a run of ``scenario`` would build (defaults filled in)."""
    return build_run_config({"scenario": {"name": scenario}, "algo": {"name": name}}).algo


def actor_params(algo):
    return torch.cat([p.detach().flatten().clone() for p in algo.policy.parameters()])


@pytest.mark.parametrize(
    ("scenario", "name"), [("navigation", "mappo"), ("collision", "mappo"), ("navigation", "ippo")]
)
def test_update_finite_and_moves_actors(scenario, name):
    torch.manual_seed(0)
    env = make_env(scenario, "perfect", num_envs=8, seed=0)
    algo = MAPPO(MAPPOConfig(name=name, **SMALL), env, 1000)
    assert isinstance(algo, Algorithm) and algo.trainable and algo.buffer is None
    batch = collect(env, algo.explore_policy, steps=T)
    assert batch.shape == (8, T)
    for g, d in algo.groups.items():
        assert batch[g, "action_log_prob"].shape == (8, T, d["n"])
        assert bool((batch[g, "action"].abs() <= 1).all())
    before = actor_params(algo)
    logs = algo.update(batch)
    assert algo.frames == batch.numel()
    for g in algo.groups:
        for key in ("loss_objective", "loss_critic", "loss_entropy", "entropy"):
            assert f"{key}_{g}" in logs
        # advantages and targets are per agent, on the [E, T] layout
        n = algo.groups[g]["n"]
        assert batch[g, "advantage"].shape == (8, T, n, 1)
        assert batch[g, "value_target"].shape == (8, T, n, 1)
    assert all(torch.isfinite(torch.tensor(v)) for v in logs.values())
    assert not torch.equal(before, actor_params(algo))


def test_advantage_is_gae_on_team_reward():
    """With γ = λ = 1 the value target of step 0 is the first episode's team return, plus the
    group's V(s') when the episode was truncated rather than terminated."""
    env = make_env("navigation", "perfect", num_envs=4, seed=1)
    algo = MAPPO(MAPPOConfig(gamma=1.0, lmbda=1.0, **SMALL), env, 1000)
    batch = collect(env, algo.policy)
    algo.advantages(batch)
    done = batch["next", "done"][..., 0]
    first = done.float().argmax(-1)
    for e in range(4):
        t = int(first[e])
        for g in algo.groups:
            ret = batch["next", g, "reward"][e, : t + 1, 0, 0].sum()
            if not bool(batch["next", "terminated"][e, t]):  # truncated: bootstrap V_g(s')
                ret = ret + batch["next", g, "state_value"][e, t, 0, 0]
            torch.testing.assert_close(batch[g, "value_target"][e, 0, 0, 0], ret)


def test_mappo_critic_reads_state_ippo_reads_own_observation():
    env = make_env("navigation", "perfect", num_envs=4, seed=0)
    mappo = MAPPO(MAPPOConfig(name="mappo"), env, 1000)
    ippo = MAPPO(MAPPOConfig(name="ippo"), env, 1000)
    for g in mappo.groups:
        assert list(mappo.loss[g].critic_network.in_keys) == ["state"]
        assert "state" not in ippo.loss[g].critic_network.in_keys
        assert (g, "observation") in ippo.loss[g].critic_network.in_keys
    assert ("ships", "message_in") in ippo.loss["ships"].critic_network.in_keys

    td = env.reset()

    def values(algo, data):
        out = {}
        for g, loss in algo.loss.items():
            with loss.critic_network_params.to_module(loss.critic_network):
                out[g] = loss.critic_network(data.clone())[g, "state_value"]
        return out

    obs_changed = td.clone()
    obs_changed["ships", "observation"] = obs_changed["ships", "observation"] + 1.0
    state_changed = td.clone()
    state_changed["state"] = state_changed["state"] + 1.0
    for g in mappo.groups:
        n = mappo.groups[g]["n"]
        assert values(mappo, td)[g].shape == (4, n, 1)
        assert torch.equal(values(mappo, td)[g], values(mappo, obs_changed)[g])
        assert not torch.equal(values(mappo, td)[g], values(mappo, state_changed)[g])
    assert torch.equal(values(ippo, td)["ships"], values(ippo, state_changed)["ships"])
    assert not torch.equal(values(ippo, td)["ships"], values(ippo, obs_changed)["ships"])


def test_policy_deterministic_is_tanh_of_loc_and_state_round_trip():
    env = make_env("collision", None, num_envs=4, seed=0)
    algo = make_algo(resolved("collision", "ippo"), env, 1000)
    assert isinstance(algo, MAPPO) and algo.cfg.name == "ippo"
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        a = algo.policy(td.clone())
        b = algo.policy(td.clone())
    torch.testing.assert_close(a["ships", "action"], b["ships", "action"])
    torch.testing.assert_close(a["ships", "action"], a["ships", "loc"].tanh())

    other = make_algo(resolved("collision", "ippo"), env, 1000)
    algo.update(collect(env, algo.explore_policy, steps=10))
    other.load_state_dict(algo.state_dict())
    assert torch.equal(actor_params(algo), actor_params(other))
    assert other.frames == algo.frames == 40


def test_smoke_training_writes_eval(tmp_path):
    from marine_rl.experiment import train

    raw = {
        "seed": 0,
        "device": "cpu",
        "scenario": {"name": "navigation"},
        "algo": {"name": "mappo"},
        "channel": None,
        "experiment": {
            "frames": 1000,
            "num_envs": 8,
            "eval_interval": 1000,
            "eval_episodes": 16,
            "final_eval_episodes": 32,
            "checkpoint_interval": 1000,
            "progress": False,
        },
    }
    summary = train(raw, tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved["algo"] == "mappo" and saved["frames"] >= 1000
    assert 0.0 <= saved["success_rate"] <= 1.0
    assert summary["success_rate"] == saved["success_rate"]
    assert (tmp_path / "checkpoint.pt").exists()


def test_registered_and_yaml_complete():
    for name in ("mappo", "ippo"):
        assert ALGORITHMS[name].config is MAPPOConfig
        assert ALGORITHMS[name].algo_class() is MAPPO
        # the YAML files are thin: a defaults list naming the schema (ippo: mappo's, renamed)
        conf = load_conf("algo", name)
        assert conf == ({} if name == "mappo" else {"name": "ippo"})
        validate(MAPPOConfig(**conf), "algo.")
        composed = compose("config", ["+scenario=navigation", f"+algo={name}"])["algo"]
        assert composed == asdict(MAPPOConfig(name=name))
        assert set(composed) == set(MAPPOConfig.__dataclass_fields__)
        assert resolved("navigation", name) == MAPPOConfig(name=name)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("name", "ppo"),
        ("lr", 0.0),
        ("lr", -1e-3),
        ("clip_epsilon", 0.0),
        ("entropy_coeff", -0.1),
        ("gamma", 1.5),
        ("lmbda", -0.1),
        ("epochs", 0),
        ("minibatch_size", 1),
        ("max_grad_norm", 0.0),
        ("loss_critic_type", "huber"),
        ("actor_hidden", []),
        ("critic_hidden", [64, 0]),
        ("init_scale", 0.0),
    ],
)
def test_bad_config_names_field(field, value):
    with pytest.raises(ConfigError, match=rf"^algo\.{field}=") as err:
        validate(MAPPOConfig(**{field: value}), "algo.")
    assert "\n" not in str(err.value)
