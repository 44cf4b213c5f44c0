"""Fleet networks (algo.fleet): set encoders that ignore the other ships' order, take any number
of ships with the same weights, and MADDPG built on them."""

import pytest
import torch

from marine_rl.algos import make_algo
from marine_rl.algos.fleet import FleetActor, FleetCritic, FleetLayout, SetPool
from marine_rl.config.run import build_run_config
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError
from marine_rl.maritime.sensing import SENSED_FEATURES

LAYOUT = FleetLayout(own=9, sensed_slots=3, sensed_features=SENSED_FEATURES, message=3)
OBS = LAYOUT.own + LAYOUT.sensed_slots * SENSED_FEATURES


def inputs(n: int, batch: int = 5, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(batch, n, OBS, generator=g)
    slots = obs[..., LAYOUT.own :].unflatten(-1, (-1, SENSED_FEATURES))
    slots[..., -1] = (torch.rand(slots.shape[:-1], generator=g) < 0.7).float()  # presence
    slots[slots[..., -1] == 0] = 0.0
    messages = torch.randn(batch, n, (n - 1) * LAYOUT.message, generator=g)
    actions = torch.rand(batch, n, 2 + LAYOUT.message, generator=g) * 2 - 1
    return obs, messages, actions


def test_set_pool_ignores_order_and_masked_elements():
    pool = SetPool(4, 8)
    x = torch.randn(3, 6, 4)
    mask = torch.tensor([True, False, True, True, False, True]).expand(3, 6)
    perm = torch.tensor([5, 2, 0, 3, 1, 4])
    assert torch.allclose(pool(x, mask), pool(x[:, perm], mask[:, perm]), atol=1e-6)
    changed = x.clone()
    changed[:, 1] = 100.0  # a masked element does not count
    assert torch.allclose(pool(x, mask), pool(changed, mask), atol=1e-6)
    assert torch.equal(pool(x, torch.zeros(3, 6, dtype=torch.bool)), torch.zeros(3, 16))


def test_actor_ignores_the_order_of_senders_and_slots():
    actor = FleetActor(LAYOUT, 5, [32, 32])
    obs, messages, _ = inputs(4)
    out = actor(obs, messages)
    senders = messages.unflatten(-1, (3, LAYOUT.message))[..., [2, 0, 1], :].flatten(-2)
    slots = obs[..., LAYOUT.own :].unflatten(-1, (3, SENSED_FEATURES))[..., [1, 2, 0], :]
    shuffled = torch.cat((obs[..., : LAYOUT.own], slots.flatten(-2)), dim=-1)
    assert torch.allclose(actor(shuffled, senders), out, atol=1e-5)
    assert not torch.allclose(actor(obs, messages.flip(-1)), out, atol=1e-3)  # it does listen


@pytest.mark.parametrize("n", [2, 3, 6, 10])
def test_the_same_weights_run_any_fleet_size(n):
    actor, critic = FleetActor(LAYOUT, 5, [32]), FleetCritic(LAYOUT, OBS, 5, [32])
    obs, messages, actions = inputs(n)
    assert actor(obs, messages).shape == (5, n, 5)
    assert critic(obs, messages, actions).shape == (5, n, 1)


def test_critic_is_equivariant_in_the_ships():
    """Relabelling the ships relabels their Q values (messages follow their senders)."""
    critic = FleetCritic(LAYOUT, OBS, 5, [32])
    n = 3
    obs, _, actions = inputs(n)
    sent = torch.randn(5, n, LAYOUT.message)
    others = torch.stack([torch.cat((torch.arange(i), torch.arange(i + 1, n))) for i in range(n)])

    def heard(m):  # what each ship hears, senders in index order
        return m[:, others].flatten(-2)

    perm = torch.tensor([2, 0, 1])
    q = critic(obs, heard(sent), actions)
    q_perm = critic(obs[:, perm], heard(sent[:, perm]), actions[:, perm])
    assert torch.allclose(q_perm, q[:, perm], atol=1e-5)


def fleet_run(n: int = 2, **scenario):
    scenario = {"name": "collision", "n_ships": n, "sensing": "ais", "frame": "ego", **scenario}
    return build_run_config(
        {"scenario": scenario, "algo": {"name": "maddpg", "fleet": True, "batch_size": 64}}
    )


def test_maddpg_fleet_trains_and_acts_at_another_fleet_size():
    run = fleet_run(2)
    env = make_env(run.scenario, run.channel, num_envs=4, seed=0, compile_kernels=False)
    algo = make_algo(run.algo, env, 4000, "cpu")
    with torch.no_grad():  # as a collector collects
        batch = env.rollout(40, algo.explore_policy, break_when_any_done=False)
    losses = algo.update(batch.reshape(-1))
    assert losses and all(torch.isfinite(torch.tensor(v)) for v in losses.values())
    run4 = fleet_run(4)
    env4 = make_env(run4.scenario, run4.channel, num_envs=3, seed=0, compile_kernels=False)
    algo4 = make_algo(run4.algo, env4, 4000, "cpu")
    algo4.load_state_dict(algo.state_dict())
    td = algo4.policy(env4.reset())
    assert td["ships", "action"].shape == (3, 4, 5)
    for a, b in zip(algo.actor_params, algo4.actor_params, strict=True):
        assert torch.equal(a, b)


def test_fleet_needs_maddpg_on_collision():
    run = build_run_config(
        {"scenario": {"name": "navigation"}, "algo": {"name": "maddpg", "fleet": True}}
    )
    env = make_env(run.scenario, run.channel, num_envs=2, seed=0, compile_kernels=False)
    with pytest.raises(ConfigError, match=r"algo\.fleet=true"):
        make_algo(run.algo, env, 1000, "cpu")


SMOKE = [
    "+scenario=collision",
    "+algo=maddpg",
    "+experiment=smoke",
    "algo.fleet=true",
    "algo.batch_size=64",
    "algo.updates_per_batch=2",
    "scenario.frame=ego",
    "scenario.sensing=ais",
]


def test_init_from_starts_a_larger_fleet_from_a_smaller_fleets_policy(tmp_path):
    """A curriculum step: a 3-ship run starts from a 2-ship fleet policy's networks."""
    from marine_rl.experiment import Experiment
    from marine_rl.experiment.checkpoint import load_checkpoint

    first = Experiment.from_overrides(SMOKE, tmp_path / "n2")
    first.run()
    saved = load_checkpoint(tmp_path / "n2")["algo"]["loss"]
    second = Experiment.from_overrides(
        [*SMOKE, "scenario.n_ships=3", f"experiment.init_from={tmp_path / 'n2'}"], tmp_path / "n3"
    )
    for key, value in second.algo.loss.state_dict().items():
        assert torch.equal(value, saved[key]), key
    assert second.algo.frames == 0 and len(second.algo.buffer) == 0
    with pytest.raises(ConfigError, match=r"experiment\.init_from: model '/nonexistent'"):
        Experiment.from_overrides([*SMOKE, "experiment.init_from=/nonexistent"], tmp_path / "y")
    plain = [a for a in SMOKE if a != "algo.fleet=true"]
    with pytest.raises(ConfigError, match=r"experiment\.init_from: its networks do not fit"):
        Experiment.from_overrides(
            [*plain, f"experiment.init_from={tmp_path / 'n2'}"], tmp_path / "x"
        )


def test_absent_ships_do_not_change_the_losses():
    """With a mix of fleet sizes the losses average over present ships: what an absent ship
    'observes' or 'does' in the batch changes nothing."""
    scenario = {"n_ships": 4, "fleet_sizes": [2, 3]}
    run = fleet_run(**scenario)
    env = make_env(run.scenario, run.channel, num_envs=16, seed=0, compile_kernels=False)
    algo = make_algo(run.algo, env, 4000, "cpu")
    with torch.no_grad():
        batch = env.rollout(10, algo.explore_policy, break_when_any_done=False).reshape(-1)
    batch = batch.select(*algo.keys)
    absent = ~batch["ships", "present"]
    assert bool(absent.any())
    changed = batch.clone()
    for key in (("ships", "observation"), ("ships", "action"), ("next", "ships", "observation")):
        value = changed.get(key)
        changed.set(key, torch.where(absent.unsqueeze(-1), torch.randn_like(value), value))
    torch.manual_seed(0)
    out = algo.loss(batch)
    torch.manual_seed(0)
    out_changed = algo.loss(changed)
    for key in ("loss_value_ships", "loss_actor_ships"):
        assert torch.allclose(out[key], out_changed[key], atol=1e-5), key
