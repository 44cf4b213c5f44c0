"""Gumbel-softmax action heads (discrete actions of Lowe et al.) for MADDPG / IDDPG, the
reference preset and per-tensor gradient clipping."""

import math

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from marine_rl.algos.maddpg import MADDPG, clip_grad_per_tensor_
from marine_rl.algos.networks import GumbelSoftmaxHead, gumbel_softmax
from marine_rl.config.algo import MADDPGConfig
from marine_rl.config.run import build_run_config
from marine_rl.config.schema import validate
from marine_rl.config.store import compose_run
from marine_rl.envs import make_env
from marine_rl.errors import ConfigError

pytest.importorskip("mpe2")

MPE = {"name": "mpe_speaker_listener", "listener_action": "mpe"}


def _cfg(scenario=MPE, **algo) -> MADDPGConfig:
    raw = {"scenario": dict(scenario), "algo": {"name": "maddpg", **algo}}
    return build_run_config(raw).algo


def _algo(scenario=MPE, num_envs=4, **algo):
    torch.manual_seed(0)
    env = make_env(dict(scenario), num_envs=num_envs, seed=0)
    return MADDPG(_cfg(scenario, **algo), env, total_frames=1000), env


def test_gumbel_softmax_argmax_is_categorical_of_softmax():
    # Gumbel-max: argmax(logits + g) ~ Categorical(softmax(logits)); the relaxation keeps it
    torch.manual_seed(0)
    logits = torch.tensor([1.0, 0.0, -1.0, 0.5])
    n = 40_000
    p = gumbel_softmax(logits.expand(n, 4), tau=1.0)
    torch.testing.assert_close(p.sum(-1), torch.ones(n))
    freq = torch.bincount(p.argmax(-1), minlength=4).float() / n
    expected = torch.softmax(logits, -1)
    sigma = (expected * (1 - expected) / n).sqrt()
    assert torch.all((freq - expected).abs() < 4 * sigma)
    # a low temperature drives the sample to a one-hot
    cold = gumbel_softmax(logits.expand(1000, 4), tau=0.01)
    assert float(cold.max(-1).values.mean()) > 0.99


def test_head_samples_when_exploring_and_is_deterministic_softmax_otherwise():
    logits = torch.randn(64, 1, 5, requires_grad=True)
    head = GumbelSoftmaxHead(tau=1.0, deterministic="softmax")
    with set_exploration_type(ExplorationType.RANDOM):
        a, b = head(logits), head(logits)
    assert not torch.equal(a, b)  # a fresh sample each call
    p = (a + 1) / 2  # the house range [-1, 1] holds 2p - 1 for p on the simplex
    torch.testing.assert_close(p.sum(-1), torch.ones(64, 1))
    assert p.min() >= 0 and (a.abs() < 1).float().mean() > 0.5  # soft, not hard
    a.sum().backward()  # relaxed: the gradient reaches the logits
    assert logits.grad.abs().sum() > 0
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        d1, d2 = head(logits), head(logits)
        s1, s2 = (GumbelSoftmaxHead(1.0, "sample")(logits) for _ in range(2))
    torch.testing.assert_close(d1, 2 * torch.softmax(logits, -1) - 1)
    assert torch.equal(d1, d2) and not torch.equal(s1, s2)  # "sample": openai evaluates so


def test_hard_head_emits_one_hots_differentiated_straight_through():
    torch.manual_seed(0)
    logits = torch.randn(4000, 1, 5, requires_grad=True)
    head = GumbelSoftmaxHead(tau=1.0, deterministic="softmax", hard=True)
    with set_exploration_type(ExplorationType.RANDOM):
        a = head(logits)
    p = (a + 1) / 2
    one_hot = (p == p.max(-1, keepdim=True).values).float()
    torch.testing.assert_close(p, one_hot, atol=1e-6, rtol=0)  # one-hots (to rounding)
    # the one-hot is the Gumbel-max sample: a draw from Categorical(softmax(logits))
    freq = one_hot[:, 0].mean(0)
    expected = torch.softmax(logits, -1)[:, 0].mean(0).detach()
    assert torch.all((freq - expected).abs() < 4 * (expected * (1 - expected) / 4000).sqrt())
    (p * torch.arange(5.0)).sum().backward()  # the soft sample's gradient reaches the logits
    assert logits.grad.abs().sum() > 0
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        assert torch.equal(((head(logits) + 1) / 2).sum(-1), torch.ones(4000, 1))
    with set_exploration_type(ExplorationType.DETERMINISTIC):  # the mode: the argmax one-hot
        mode = (head(logits) + 1) / 2
    assert torch.equal(mode.argmax(-1), logits.argmax(-1))
    assert torch.equal(mode.sum(-1), torch.ones(4000, 1))


def test_target_action_is_a_sample_or_the_mode():
    logits = torch.randn(64, 1, 3)
    for hard in (False, True):
        sample = GumbelSoftmaxHead(hard=hard, target="sample")
        mode = GumbelSoftmaxHead(hard=hard, target="mode")
        assert not torch.equal(sample.target_action(logits), sample.target_action(logits))
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            torch.testing.assert_close(mode.target_action(logits), mode(logits))


def test_action_head_fields_name_the_field_and_the_allowed_values():
    cfg = MADDPGConfig()
    assert cfg.heads(["speaker", "listener"]) == {"speaker": "tanh", "listener": "tanh"}
    cfg = MADDPGConfig(action_head="gumbel")
    assert cfg.heads(["speaker", "listener"]) == {"speaker": "gumbel", "listener": "gumbel"}
    cfg = MADDPGConfig(action_head="gumbel", action_head_groups=["speaker"])
    assert cfg.heads(["speaker", "listener"]) == {"speaker": "gumbel", "listener": "tanh"}
    with pytest.raises(ConfigError, match=r"algo.action_head_groups=.*'ships'.*speaker"):
        MADDPGConfig(action_head_groups=["ships"]).heads(["speaker", "listener"])
    with pytest.raises(ConfigError, match=r"algo.action_head='softmax'.*tanh, gumbel"):
        validate(MADDPGConfig(action_head="softmax"), "algo.")
    with pytest.raises(ConfigError, match=r"algo.action_head_groups=\[\]"):
        validate(MADDPGConfig(action_head_groups=[]), "algo.")
    with pytest.raises(ConfigError, match=r"algo.grad_clip_mode='norm'.*global, tensor"):
        validate(MADDPGConfig(grad_clip_mode="norm"), "algo.")
    with pytest.raises(ConfigError, match=r"algo.gumbel_target='argmax'.*sample, mode"):
        validate(MADDPGConfig(gumbel_target="argmax"), "algo.")


def test_gumbel_groups_explore_by_sampling_and_the_env_gets_the_soft_sample():
    algo, env = _algo(action_head="gumbel", action_head_groups=["speaker"])
    assert list(algo.noise) == ["listener"]  # OU only on the tanh group
    torch.manual_seed(1)
    td = env.rollout(3, algo.explore_policy, break_when_any_done=False)
    speaker = td.get(("speaker", "action"))[..., 0, :]  # [E, T, 3]: what the buffer stores
    p = (speaker + 1) / 2
    torch.testing.assert_close(p.sum(-1), torch.ones(p.shape[:-1]))
    # mpe2 got p itself: the listener hears it as the speaker's comm state one step later
    heard = td.get(("next", "listener", "observation"))[..., 0, 8:]
    torch.testing.assert_close(heard, p, atol=1e-6, rtol=0)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        det = algo.policy(td[:, 0].clone())
    logits = det.get(("speaker", "action_logits"))
    torch.testing.assert_close(det.get(("speaker", "action")), 2 * torch.softmax(logits, -1) - 1)


def test_loss_samples_gumbel_targets_and_penalises_logits():
    batch_env = make_env(MPE, num_envs=4, seed=0)
    torch.manual_seed(0)
    batch = batch_env.rollout(8, break_when_any_done=False).reshape(-1)
    algo, _ = _algo(action_head="gumbel", logit_penalty=0.0)
    tanh, _ = _algo(logit_penalty=0.0)
    with torch.no_grad():
        targets = [algo.loss(batch)["target_listener"] for _ in range(2)]
        assert targets[0] != targets[1]  # a fresh target-actor sample at s' (openai/maddpg)
        assert tanh.loss(batch)["target_listener"] == tanh.loss(batch)["target_listener"]
        torch.manual_seed(3)
        plain = algo.loss(batch)["loss_actor_listener"]
        algo.loss.logit_penalty = 1e-3
        torch.manual_seed(3)
        penalised = algo.loss(batch)["loss_actor_listener"]
        logits = algo.policy(batch.clone()).get(("listener", "action_logits"))
    torch.testing.assert_close(penalised - plain, 1e-3 * logits.pow(2).mean())
    # the actor update differentiates through the relaxed sample
    algo.loss(batch)["loss_actor_listener"].backward()
    grads = [p.grad for p in algo.loss.actor_listener_params.values(True, True)]
    assert all(g is not None and g.abs().sum() > 0 for g in grads)


def test_gumbel_head_refused_where_the_action_is_not_categorical():
    with pytest.raises(ConfigError, match=r"algo.action_head='gumbel' for group 'listener'"):
        _algo(scenario={"name": "mpe_speaker_listener"}, action_head="gumbel")
    # binary messages (bsc): the speaker's bits already have their Gumbel head
    torch.manual_seed(0)
    env = make_env("navigation", "bsc", num_envs=2, seed=0)
    cfg = build_run_config(
        {"scenario": {"name": "navigation"}, "algo": {"name": "maddpg", "action_head": "gumbel"}}
    ).algo
    with pytest.raises(ConfigError, match=r"group 'speaker': its messages are bits"):
        MADDPG(cfg, env, total_frames=1000)


def test_per_tensor_clip_is_tf_clip_by_norm():
    params = [torch.zeros(3, 4, requires_grad=True), torch.zeros(5, requires_grad=True)]
    params[0].grad = torch.full((3, 4), 1.0)  # norm sqrt(12) > 0.5: scaled to 0.5
    params[1].grad = torch.full((5,), 0.1)  # norm 0.22 < 0.5: kept
    small = params[1].grad.clone()
    clip_grad_per_tensor_(params, 0.5)
    assert float(params[0].grad.norm()) == pytest.approx(0.5, rel=1e-6)
    torch.testing.assert_close(params[0].grad, torch.full((3, 4), 0.5 / math.sqrt(12)))
    torch.testing.assert_close(params[1].grad, small)


def test_reference_preset_composes_the_openai_hyperparameters():
    run = compose_run(
        [
            "+scenario=mpe_speaker_listener",
            "scenario.listener_action=mpe",
            "+algo=maddpg_reference",
            "+experiment=maddpg_reference",
        ]
    )
    a = run.algo
    assert (a.name, a.actor_hidden, a.critic_hidden) == ("maddpg", [64, 64], [64, 64])
    assert (a.lr_actor, a.lr_critic, a.gamma, a.tau) == (1e-2, 1e-2, 0.95, 0.01)
    assert (a.batch_size, a.buffer_size, a.grad_clip, a.grad_clip_mode) == (
        1024,
        1_000_000,
        0.5,
        "tensor",
    )
    assert (a.logit_penalty, a.action_penalty, a.action_head) == (1e-3, 0.0, "gumbel")
    assert a.warmup_frames == 1024 * 25  # openai: batch x episode length before updating
    # one update every 100 env steps: 4 envs x 25 steps per batch, one update per batch
    frames_per_batch = run.experiment.num_envs * run.scenario.max_cycles
    assert frames_per_batch / a.updates_per_batch == 100
    assert run.experiment.frames == 60_000 * 25
    algo, _ = _algo(**{k: v for k, v in vars(a).items() if k != "name"})
    assert not algo.noise and algo.heads == {"speaker": "gumbel", "listener": "gumbel"}
    assert (a.gumbel_hard, a.gumbel_eval, a.gumbel_target) == (False, "sample", "sample")


SPEAKER_LISTENER = ["+scenario=mpe_speaker_listener", "scenario.listener_action=mpe"]


def _presets(base: str, preset: str):
    """Two algo presets on speaker–listener and the fields in which the second differs."""
    a = compose_run([*SPEAKER_LISTENER, f"+algo={base}"]).algo
    b = compose_run([*SPEAKER_LISTENER, f"+algo={preset}"]).algo
    return b, {k for k, v in vars(b).items() if getattr(a, k) != v}


def test_onehot_preset_is_the_reference_with_one_hot_actions():
    onehot, changed = _presets("maddpg_reference", "maddpg_onehot")
    assert changed == {"gumbel_hard", "gumbel_eval"}
    assert (onehot.gumbel_hard, onehot.gumbel_eval) == (True, "softmax")
    algo, env = _algo(**{k: v for k, v in vars(onehot).items() if k != "name"})
    torch.manual_seed(0)
    td = env.rollout(3, algo.explore_policy, break_when_any_done=False)
    for g in ("speaker", "listener"):  # the env, and so the buffer, gets one-hots
        p = (td.get((g, "action")) + 1) / 2
        torch.testing.assert_close(p, (p > 0.5).float(), atol=1e-6, rtol=0)


def test_comm_preset_is_the_onehot_one_with_n_step_targets_signalling_and_a_short_buffer():
    comm, changed = _presets("maddpg_onehot", "maddpg_comm")
    assert changed == {"n_steps", "signalling", "buffer_size"}
    assert (comm.n_steps, comm.signalling, comm.buffer_size) == (5, 1.0, 200_000)
    # session 10's X12 runs (maddpg_onehot_nstep5_signalling) are the preset with openai's buffer
    overrides = ["+algo=maddpg_onehot", "algo.n_steps=5", "algo.signalling=1.0"]
    runs = compose_run([*SPEAKER_LISTENER, *overrides, "algo.buffer_size=200000"])
    assert vars(runs.algo) == vars(comm)


def test_signalling_information_is_the_batch_mutual_information():
    from marine_rl.algos.losses import signalling_information

    words = torch.eye(3).repeat(50, 1).unsqueeze(1) * 40.0  # a word per goal, near one-hot
    torch.testing.assert_close(signalling_information(words), torch.tensor(math.log(3)))
    one_word = torch.tensor([40.0, 0.0, 0.0]).expand(150, 1, 3)  # the same word for all
    assert abs(float(signalling_information(one_word))) < 1e-6
    assert abs(float(signalling_information(torch.zeros(150, 1, 3)))) < 1e-6  # uniform blur


def test_signalling_bonus_enters_the_speaker_actor_loss_only():
    batch_env = make_env(MPE, num_envs=4, seed=0)
    torch.manual_seed(0)
    batch = batch_env.rollout(8, break_when_any_done=False).reshape(-1)
    algo, _ = _algo(action_head="gumbel", signalling=0.5)
    assert algo.loss.signalling == {"speaker": 0.5}
    torch.manual_seed(3)
    out = algo.loss(batch)
    algo.loss.signalling = {}
    torch.manual_seed(3)
    plain = algo.loss(batch)
    assert "signalling_speaker" in out.keys() and "signalling_listener" not in out.keys()
    bonus = out["signalling_speaker"]
    assert 0 <= float(bonus) <= math.log(3) + 1e-6
    torch.testing.assert_close(out["loss_actor_speaker"], plain["loss_actor_speaker"] - 0.5 * bonus)
    torch.testing.assert_close(out["loss_actor_listener"], plain["loss_actor_listener"])
    with pytest.raises(ConfigError, match=r"algo.signalling=0.5: .*allowed 0 here"):
        _algo(scenario={"name": "mpe_speaker_listener"}, signalling=0.5)  # a tanh speaker


def test_sampled_evaluation_is_seeded_and_leaves_the_global_stream_alone():
    from marine_rl.experiment.evaluation import evaluate_policy

    algo, env = _algo(action_head="gumbel", gumbel_eval="sample", num_envs=8)
    torch.manual_seed(5)
    before = torch.get_rng_state()
    a, _, ra = evaluate_policy(env, algo.policy, 3)
    assert torch.equal(torch.get_rng_state(), before)  # the caller's stream is untouched
    b, _, rb = evaluate_policy(env, algo.policy, 3)
    assert a == b and torch.equal(ra["speaker", "action"], rb["speaker", "action"])
    _, _, rc = evaluate_policy(env, algo.policy, 4)
    assert not torch.equal(ra["speaker", "action"], rc["speaker", "action"])
