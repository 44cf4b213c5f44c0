"""MADDPGLoss across heterogeneous groups, the Gumbel message head, learning."""

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marine_rl.algos import MADDPG, Algorithm, MADDPGLoss, make_algo
from marine_rl.algos.networks import GumbelMessageHead, group_dims
from marine_rl.config.algo import MADDPGConfig
from marine_rl.config.registry import ALGORITHMS
from marine_rl.config.run import build_run_config
from marine_rl.envs import make_env
from marine_rl.experiment import Experiment, evaluate_policy, train


def _batch(env, steps=6):
    torch.manual_seed(0)
    return env.rollout(steps, break_when_any_done=False).reshape(-1)


def _cfg(scenario="navigation", **algo) -> MADDPGConfig:
    """The MADDPG config a run of ``scenario`` builds: ``None`` fields take its defaults."""
    raw = {"scenario": {"name": scenario}, "algo": {"name": "maddpg", **algo}}
    return build_run_config(raw).algo


def _algo(name="maddpg", scenario="navigation", channel="perfect"):
    torch.manual_seed(0)
    env = make_env(scenario, channel, num_envs=8, seed=0)
    return MADDPG(_cfg(scenario, name=name), env, total_frames=1000), env


@pytest.mark.parametrize("scenario", ["navigation", "collision"])
def test_config_resolves_the_scenario_defaults(scenario):
    cfg = _cfg(scenario)
    assert isinstance(cfg, MADDPGConfig) and cfg.name == "maddpg"
    # every None is filled but the anneal length (None: 60% of the run's frames) and the
    # groups of action_head and of gumbel_hard (None: all)
    unset = [k for k, v in vars(cfg).items() if v is None]
    assert unset == ["noise_anneal_frames", "action_head_groups", "gumbel_hard_groups"]
    expected = {
        "navigation": ([64, 64, 64], [64, 64], 2e-3, 1e-2, 1024, 0.5, 1e-3),
        "collision": ([256, 256], [128, 128], 5e-4, 1e-3, 512, 0.3, 0.0),
    }[scenario]
    got = (
        cfg.actor_hidden,
        cfg.critic_hidden,
        cfg.lr_actor,
        cfg.lr_critic,
        cfg.batch_size,
        cfg.ou_sigma,
        cfg.logit_penalty,
    )
    assert got == expected and cfg.updates_per_batch == 64
    # a value given wins over the scenario's default
    assert _cfg(scenario, batch_size=32, lr_actor=1e-4).batch_size == 32
    assert _cfg(scenario, name="iddpg").lr_critic == cfg.lr_critic
    # the registry builds MADDPG for both names, through make_algo
    env = make_env(scenario, None, num_envs=2, seed=0)
    for name in ("maddpg", "iddpg"):
        assert ALGORITHMS[name].config is MADDPGConfig
        algo = make_algo(_cfg(scenario, name=name), env, 1000)
        assert type(algo) is MADDPG and isinstance(algo, Algorithm)
        assert algo.trainable and algo.buffer is not None and isinstance(algo.loss, MADDPGLoss)


def test_group_dims_read_from_specs():
    _, env = _algo()
    dims = group_dims(env)
    assert dims["speaker"] == {"n": 1, "obs": 3, "message": 0, "action": 2}
    assert dims["ships"] == {"n": 1, "obs": 11, "message": 2, "action": 2}


def test_centralised_critic_sees_the_other_groups_action_and_iddpg_does_not():
    for name, expect in (("maddpg", True), ("iddpg", False)):
        algo, env = _algo(name)
        td = _batch(env)
        td[("speaker", "action")].requires_grad_(True)
        q = algo.loss.critic_ships(td.copy())[("ships", "state_action_value")]
        (grad,) = torch.autograd.grad(q.sum(), td[("speaker", "action")], allow_unused=True)
        sees = grad is not None and bool(grad.abs().sum() > 0)
        assert sees == expect, name


def test_targets_use_target_networks_of_every_group():
    algo, env = _algo()
    td = _batch(env)
    before = algo.loss(td)
    # moving the online speaker actor changes the actor losses but not the TD targets, which
    # are built with the target speaker actor at s'
    with torch.no_grad():
        for p in algo.loss.actor_speaker_params.values(True, True):
            p.add_(torch.randn_like(p))
    after = algo.loss(td)
    for g in ("speaker", "ships"):
        torch.testing.assert_close(before[f"target_{g}"], after[f"target_{g}"])
    assert not torch.allclose(before["loss_actor_speaker"], after["loss_actor_speaker"])
    # a soft update moves the target speaker actor, and with it the targets
    algo.target_updater.step()
    moved = algo.loss(td)
    assert not torch.allclose(moved["target_ships"], before["target_ships"])


def test_update_changes_actors_and_keeps_losses_finite():
    algo, env = _algo(scenario="collision", channel="awgn")
    algo.cfg.batch_size = 32
    algo.buffer._batch_size = 32
    params = [p.detach().clone() for p in algo.actor_params]
    with torch.no_grad():
        batch = env.rollout(10, algo.explore_policy, break_when_any_done=False)
    logs = algo.update(batch)
    assert logs and all(torch.isfinite(torch.tensor(v)) for v in logs.values())
    assert any(not torch.equal(a, b) for a, b in zip(params, algo.actor_params, strict=True))


def test_gumbel_head_is_hard_everywhere_straight_through_and_argmax_when_deterministic():
    torch.manual_seed(0)
    head = GumbelMessageHead(physical_dims=2, message_bits=3)
    x = torch.randn(1000, 2 + 6, requires_grad=True)
    with torch.no_grad():
        hard = head(x)
    assert set(hard[:, 2:].unique().tolist()) <= {-1.0, 1.0}
    # the actor update: the critic sees hard bits, the gradient is the relaxed sample's
    st = head(x)
    torch.testing.assert_close(st[:, 2:].detach().abs(), torch.ones(1000, 3))
    st[:, 2:].sum().backward()
    assert x.grad[:, 2:].abs().sum() > 0
    # d bit / d logit_1 = 2 p (1 - p) / tau > 0 and the opposite for logit_0
    assert (x.grad[:, 3::2] >= 0).all() and (x.grad[:, 2::2] <= 0).all()
    relaxed = GumbelMessageHead(2, 3, straight_through=False)(x)
    assert ((relaxed[:, 2:] > -1) & (relaxed[:, 2:] < 1)).all()
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        det = head(x)
    logits = x.detach()[:, 2:].unflatten(-1, (3, 2))
    argmax = torch.where(logits[..., 1] > logits[..., 0], 1.0, -1.0)
    torch.testing.assert_close(det[:, 2:], argmax)
    # bit_exploration="ou": collection takes the argmax, the noise module explores
    with torch.no_grad():
        torch.testing.assert_close(GumbelMessageHead(2, 3, sample=False)(x)[:, 2:], argmax)
    # the sampled bit is 1 with probability softmax(logits)[1]
    z = torch.tensor([[0.0, 0.0, 0.0, 1.0]]).expand(20000, 4)
    with torch.no_grad():
        p1 = (GumbelMessageHead(2, 1)(z)[:, 2] > 0).float().mean()
    expected = torch.sigmoid(torch.tensor(1.0))
    assert abs(p1 - expected) < 5 * (expected * (1 - expected) / 20000) ** 0.5


def test_actor_loss_reaches_the_bits_of_a_binary_message_head():
    # TorchRL runs a loss's forward under ExplorationType.DETERMINISTIC; an argmax bit there would
    # give the speaker no gradient at all (a BSC speaker then never learns)
    torch.manual_seed(0)
    env = make_env("navigation", "bsc", num_envs=8, seed=0)
    cfg = _cfg("navigation", logit_penalty=0.0)  # only -Q reaches the logits
    algo = MADDPG(cfg, env, total_frames=1000)
    out = algo.loss(_batch(env))
    params = list(algo.loss.actor_speaker_params.values(True, True))
    grads = torch.autograd.grad(out["loss_actor_speaker"], params)
    assert all(bool(g.abs().sum() > 0) for g in grads)


def test_binary_channel_gives_the_actor_a_gumbel_head():
    algo, env = _algo(channel="bsc")
    td = env.reset()
    with torch.no_grad():
        out = algo.policy(td)
    assert set(out[("speaker", "action")].unique().tolist()) <= {-1.0, 1.0}


def _raw(scenario: str, frames: int, **algo) -> dict:
    return {
        "seed": 0,
        "device": "cpu",
        "scenario": {"name": scenario},
        "algo": {"name": "maddpg", **algo},
        "channel": None,
        "experiment": {
            "frames": frames,
            "num_envs": 64,
            "eval_interval": frames,
            "eval_episodes": 200,
            "final_eval_episodes": 400,
            "checkpoint_interval": frames,
            "progress": False,
            "threads": 1,
        },
    }


def _untrained(scenario: str, tmp_path) -> dict:
    """The final evaluation (400 episodes, seed eval_seed + 1) of the policy training starts
    from: the experiment seeds torch before building the networks, as ``train`` does."""
    exp = Experiment(_raw(scenario, 1), tmp_path, eval_episodes=400)
    seed = exp.config.experiment.eval_seed + 1
    env = make_env(scenario, None, num_envs=400, seed=seed)
    summary, _, _ = evaluate_policy(env, exp.algo.policy, seed)
    assert exp.evaluate(400) == summary  # the same episodes through the experiment
    return summary


def test_maddpg_learns_navigation(tmp_path):
    # 60k frames (≈ 1 min on one core): the untrained policy succeeds in ≈ 5% of 400 held-out
    # episodes; after training the ship must follow the speaker in at least 30% (measured 91%;
    # 46.5% before the logit penalty).
    before = _untrained("navigation", tmp_path)
    after = train(_raw("navigation", 60_000), tmp_path)
    assert after["success_rate"] >= 0.30
    assert after["success_rate"] >= before["success_rate"] + 0.2


def test_each_group_explores_with_its_own_ou_process():
    # TorchRL's OU module keeps its state under fixed root keys; two groups must not share it
    # (shared, the speaker's and the ship's first noise components correlated at ≈ 0.8).
    algo, env = _algo()
    with torch.no_grad():
        td = env.rollout(200, algo.explore_policy, break_when_any_done=False)
    a, b = (td[f"_ou_prev_noise_{g}"][..., 0].flatten() for g in ("speaker", "ships"))
    corr = float(torch.corrcoef(torch.stack([a, b]))[0, 1])
    # 8 envs x 200 steps, OU correlation time 1/θ ≈ 7 steps: ≥ 100 effective samples, so
    # independent processes give |corr| ≲ 5 / sqrt(100) = 0.5
    assert abs(corr) < 0.5


def test_maddpg_learns_collision(tmp_path):
    # 120k frames (≈ 1.5 min on one core). Untrained, no episode of 400 succeeds (return ≈ -34,
    # ships end ≈ 54 m from their goals). Measured after training: 8% success, return -27.7,
    # 42 m; seed 1: 50.5%, -12.3, 20 m. The default run (600k) reached 57% at 154k, 95.5% at 307k.
    before = _untrained("collision", tmp_path)
    after = train(_raw("collision", 120_000), tmp_path)
    assert before["success_rate"] <= 0.01
    assert after["success_rate"] >= 0.03  # ≥ 12 of 400 episodes
    assert after["return_mean"] >= before["return_mean"] + 3.0
    assert after["final_distance_mean"] <= before["final_distance_mean"] - 5.0


def test_logit_penalty_pulls_a_saturated_actor_back():
    # A navigation seed ended with every action at ±1 (tanh saturated, gradients ≈ 0, a frozen
    # policy). The logit penalty acts on the pre-squash outputs, so its gradient survives.
    grads = {}
    for penalty in (0.0, 1e-3):
        torch.manual_seed(0)
        env = make_env("navigation", "perfect", num_envs=8, seed=0)
        algo = MADDPG(_cfg("navigation", logit_penalty=penalty), env, total_frames=1000)
        bias = [p for p in algo.loss.actor_ships_params.values(True, True) if p.ndim == 1][-1]
        with torch.no_grad():
            bias.fill_(20.0)  # tanh(20) = 1 - 8e-18: saturated
            batch = env.rollout(6, algo.explore_policy, break_when_any_done=False).reshape(-1)
        algo.loss(batch)["loss_actor_ships"].backward()
        grads[penalty] = bias.grad.abs().max().item()
    assert grads[0.0] < 1e-10
    assert grads[1e-3] == pytest.approx(2 * 1e-3 * 20.0 / 2, rel=0.05)  # d/db mean(b²) per dim
