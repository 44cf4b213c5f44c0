"""The plain-tensor MADDPG update against the TensorDict reference; fused, foreach and closed-form
pieces against TorchRL's; bf16 autocast."""

import random

import pytest
import torch
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import OrnsteinUhlenbeckProcessModule
from torchrl.objectives import SoftUpdate

from marine_rl.algos import MADDPG
from marine_rl.algos.maddpg import AnnealedOU
from marine_rl.config.run import build_run_config, native_bf16, upgrade_saved
from marine_rl.envs import make_env


def reference_loss(loss, td):
    """MADDPG's equations written out with the TensorDict modules (the code before the
    plain-tensor forward): each network called through ``params.to_module``."""

    def act(t, g, target):
        with loss._params("actor", g, target).to_module(loss._module("actor", g)):
            return loss._module("actor", g)(t)

    def q_of(t, g, params):
        with params.to_module(loss._module("critic", g)):
            return loss._module("critic", g)(t).get((g, "state_action_value"))

    out = {}
    with set_exploration_type(ExplorationType.DETERMINISTIC):  # as LossModule.forward
        with torch.no_grad():
            nxt = td.get("next").copy()
            for h in loss.groups:
                nxt = act(nxt, h, target=True)
            not_term = 1.0 - nxt.get("terminated").float()
        for g in loss.groups:
            reward = td.get(("next", g, "reward"))
            with torch.no_grad():
                q_next = q_of(nxt, g, loss._params("critic", g, target=True))
                y = reward + loss.gamma * not_term.unsqueeze(-1) * q_next
            q = q_of(td.copy(), g, loss._params("critic", g))
            out[f"loss_value_{g}"] = (q - y).pow(2).mean()
            out[f"q_{g}"] = q.detach().mean()
            out[f"target_{g}"] = y.mean()
            with set_exploration_type(ExplorationType.RANDOM):
                acted = act(td.copy(), g, target=False)
            q_pi = q_of(acted, g, loss._params("critic", g).detach())
            actor = -q_pi.mean()
            actor = actor + loss.action_penalty * acted.get((g, "action")).pow(2).mean()
            actor = actor + loss.logit_penalty * acted.get((g, "action_logits")).pow(2).mean()
            out[f"loss_actor_{g}"] = actor
    return out


def _algo(scenario, channel, name="maddpg", **algo):
    # float32 unless asked: the comparisons below are exact to 1e-6
    raw = {"scenario": {"name": scenario}, "algo": {"name": name, "autocast": "none", **algo}}
    cfg = build_run_config(raw).algo
    torch.manual_seed(0)
    env = make_env(scenario, channel, num_envs=8, seed=0)
    algo = MADDPG(cfg, env, total_frames=1000)
    with torch.no_grad():  # targets apart from the online networks, as after some updates
        for p in algo.loss.parameters():
            if not p.requires_grad:
                p.add_(0.05 * torch.randn_like(p))
        batch = env.rollout(6, algo.explore_policy, break_when_any_done=False).reshape(-1)
    return algo, batch


CASES = [
    ("navigation", "perfect", "maddpg", {}),  # two heterogeneous groups
    ("navigation", "perfect", "iddpg", {}),
    ("navigation", "bsc", "maddpg", {}),  # binary messages: the Gumbel head
    ("navigation", "bsc", "maddpg", {"bit_gradient": "relaxed", "bit_exploration": "gumbel"}),
    ("collision", None, "maddpg", {}),  # one group of two ships
    ("collision", None, "iddpg", {}),
    ("collision", "bsc", "maddpg", {"logit_penalty": 1e-3}),
    ("collision", None, "maddpg", {"share_params": False}),  # one actor per ship (vmapped)
]


@pytest.mark.parametrize(("scenario", "channel", "name", "algo"), CASES)
def test_loss_and_gradients_match_the_reference(scenario, channel, name, algo):
    algo_, td = _algo(scenario, channel, name, **algo)
    loss = algo_.loss
    params = algo_.actor_params + algo_.critic_params
    results = []
    for fn in (lambda t: reference_loss(loss, t), loss):
        torch.manual_seed(1)  # the same Gumbel draws
        out = dict(fn(td).items())
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        grads = torch.autograd.grad(total, params, allow_unused=True)
        results.append((out, grads))
    (ref, ref_grads), (new, new_grads) = results
    assert ref.keys() == new.keys()
    for key in ref:
        torch.testing.assert_close(new[key], ref[key], rtol=1e-6, atol=1e-7, msg=key)
    for i, (a, b) in enumerate(zip(ref_grads, new_grads, strict=True)):
        assert (a is None) == (b is None), i
        if a is not None:
            torch.testing.assert_close(b, a, rtol=1e-6, atol=1e-7)
    assert sum(g is not None and bool(g.abs().sum() > 0) for g in new_grads) == len(params)


@pytest.mark.parametrize("scenario", ["collision", "navigation"])
def test_bf16_autocast_runs_and_stays_close_to_float32(scenario):
    algo, td = _algo(scenario, None)
    fast, _ = _algo(scenario, None, autocast="bf16")
    assert fast.loss.autocast is torch.bfloat16 and algo.loss.autocast is None
    exact, approx = algo.loss(td), fast.loss(td)
    for key in exact.keys():
        assert approx[key].dtype == torch.float32
        # measured: within 1e-4 (collision) to 4e-4 (navigation) of float32
        torch.testing.assert_close(approx[key], exact[key], rtol=1e-2, atol=2e-3, msg=key)
    fast.cfg.batch_size = fast.buffer._batch_size = 16
    logs = fast.update(td)
    assert logs and all(torch.isfinite(torch.tensor(v)) for v in logs.values())


def test_annealing_in_closed_form_equals_torchrls_loop():
    spec = Bounded(-1, 1, shape=(2, 5))
    rng = random.Random(0)
    for init, end, steps in [(1.0, 0.1, 360_000), (1.0, 0.1, 7), (0.5, 0.5, 10), (2.0, 0.0, 12345)]:
        kwargs = {"eps_init": init, "eps_end": end, "annealing_num_steps": steps}
        loop, closed = OrnsteinUhlenbeckProcessModule(spec, **kwargs), AnnealedOU(spec, **kwargs)
        for frames in [0, 1, 3, 3200, *(rng.choice([1, 999, 3200, 70_000]) for _ in range(8))]:
            loop.step(frames)
            closed.step(frames)
            assert torch.equal(loop.eps, closed.eps), (init, end, steps, frames)
    assert float(closed.eps) == 0.0  # annealed to the end


def test_lr_end_anneals_both_rates_with_the_frames_and_resumes_on_the_same_schedule():
    algo, td = _algo("collision", None, lr_end=0.0, batch_size=16)  # total_frames=1000
    rates = (algo.cfg.lr_actor, algo.cfg.lr_critic)
    algo.update(td)  # 48 frames: the rates at 1 - 48/1000 of their values
    for optim, lr in zip((algo.optim_actor, algo.optim_critic), rates, strict=True):
        assert optim.param_groups[0]["lr"] == pytest.approx(lr * (1 - 48 / 1000))
    resumed, _ = _algo("collision", None, lr_end=0.0, batch_size=16)
    resumed.load_state_dict(algo.state_dict())
    for a in (algo, resumed):
        a.frames = 1000 - td.numel()  # the last batch reaches the run's end: rate 0
        a.update(td)
        assert a.optim_actor.param_groups[0]["lr"] == a.optim_critic.param_groups[0]["lr"] == 0
    before = [p.detach().clone() for p in algo.actor_params]
    algo.update(td)  # past the end the rates stay 0: the weights stay where they are
    assert all(torch.equal(p, q) for p, q in zip(algo.actor_params, before, strict=True))
    constant, _ = _algo("collision", None, batch_size=16)
    constant.update(td)
    assert constant.optim_actor.param_groups[0]["lr"] == constant.cfg.lr_actor


def test_fused_pieces_equal_torchrls():
    a, _ = _algo("navigation", "perfect")
    b, _ = _algo("navigation", "perfect")
    # the foreach soft update is SoftUpdate's lerp_ on the same tensors
    reference = SoftUpdate(b.loss, tau=b.cfg.tau)  # (its init_ copies sources to targets)
    b.loss.load_state_dict(a.loss.state_dict())
    a.target_updater.step()
    reference.step()
    for (k, x), y in zip(a.loss.state_dict().items(), b.loss.state_dict().values(), strict=True):
        assert torch.equal(x, y), k
    assert all(g["fused"] for o in (a.optim_actor, a.optim_critic) for g in o.param_groups)
    # a checkpoint from before fused Adam (foreach/fused None) loads and stays fused
    state = a.state_dict()
    for key in ("optim_actor", "optim_critic"):
        for group in state[key]["param_groups"]:
            group.update(fused=None, foreach=None)
    b.load_state_dict(state)
    assert all(g["fused"] for o in (b.optim_actor, b.optim_critic) for g in o.param_groups)


def test_sample_draws_what_the_buffer_draws():
    algo, _ = _algo("navigation", "perfect")
    env = make_env("navigation", "perfect", num_envs=8, seed=0)
    with torch.no_grad():
        rollout = env.rollout(10, algo.explore_policy, break_when_any_done=False)
    algo.buffer.extend(rollout.select(*algo.keys).reshape(-1))
    torch.manual_seed(3)
    expected = algo.buffer.sample()
    torch.manual_seed(3)
    got = algo.sample()
    assert got.batch_size == (algo.cfg.batch_size,)
    for key in algo.keys:
        assert torch.equal(got.get(key), expected.get(key)), key


def _autocast(scenario: str, **algo) -> str:
    raw = {"scenario": {"name": scenario}, "algo": {"name": "maddpg", **algo}}
    return build_run_config(raw).algo.autocast


def test_native_bf16_reads_what_torch_reads():
    amx = getattr(torch.cpu, "_is_amx_tile_supported", None)
    assert native_bf16("cpu") == bool(amx and amx())
    assert not native_bf16("cuda:0")


@pytest.mark.parametrize("amx", [True, False])
def test_collision_runs_bf16_where_the_cpu_has_it_and_older_runs_keep_float32(monkeypatch, amx):
    flags = {"avx2", "amx_tile", "amx_bf16"} if amx else {"avx2"}
    monkeypatch.setattr("marine_rl.config.run.cpu_flags", lambda: flags)
    assert _autocast("collision") == ("bf16" if amx else "none")
    assert _autocast("collision", autocast="auto") == ("bf16" if amx else "none")
    assert _autocast("collision", autocast="bf16") == "bf16"  # asked for: kept
    assert _autocast("navigation") == "none"
    cuda = {"scenario": {"name": "collision"}, "algo": {"name": "maddpg"}, "device": "cuda"}
    assert build_run_config(cuda).algo.autocast == "none"
    saved = build_run_config({"scenario": {"name": "collision"}, "algo": {"name": "iddpg"}})
    raw = saved.to_dict()
    assert raw["algo"]["autocast"] in ("bf16", "none")  # resolved before it is saved
    del raw["algo"]["autocast"]  # a run saved before the field existed ran in float32
    assert build_run_config(upgrade_saved(raw)).algo.autocast == "none"
