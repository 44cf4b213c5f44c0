"""n-step transitions (``algo.n_steps``): the vectorised sums against a per-step loop, the loss's
use of their discount, and MADDPG storing them."""

import pytest
import torch
from tensordict import TensorDict

from marine_rl.algos import MADDPG
from marine_rl.algos.nstep import DISCOUNT_KEY, n_step_transitions
from marine_rl.config.run import build_run_config
from marine_rl.envs import make_env

REWARD, OBS, TERM = ("next", "g", "reward"), ("next", "g", "observation"), ("next", "terminated")


def _batch(envs: int, steps: int, done_rate: float, seed: int) -> TensorDict:
    gen = torch.Generator().manual_seed(seed)
    done = torch.rand(envs, steps, 1, generator=gen) < done_rate
    return TensorDict(
        {
            ("next", "done"): done,
            TERM: done & (torch.rand(envs, steps, 1, generator=gen) < 0.5),
            REWARD: torch.randn(envs, steps, 3, 1, generator=gen),  # 3 agents
            OBS: torch.randn(envs, steps, 3, 4, generator=gen),
            ("g", "observation"): torch.randn(envs, steps, 3, 4, generator=gen),
        },
        batch_size=[envs, steps],
    )


def _loop_reference(batch, n, gamma):
    """Per env and step: walk forward until n steps, the episode's end or the batch's end."""
    envs, steps = batch.shape
    reward = torch.zeros_like(batch[REWARD])
    obs, term = torch.zeros_like(batch[OBS]), torch.zeros_like(batch[TERM])
    discount = torch.zeros(envs, steps, 1)
    for e in range(envs):
        for t in range(steps):
            k = 0
            while True:
                reward[e, t] += gamma**k * batch[REWARD][e, t + k]
                k += 1
                if k == n or t + k == steps or batch["next", "done"][e, t + k - 1]:
                    break
            obs[e, t], term[e, t] = batch[OBS][e, t + k - 1], batch[TERM][e, t + k - 1]
            discount[e, t] = gamma**k
    return reward, obs, term, discount


def test_hand_checked_example():
    # one env, 4 steps, its episode ending after step 1; n = 3, γ = 0.5
    batch = _batch(1, 4, 0.0, 0)
    batch["next", "done"][0, 1] = True
    batch[REWARD] = torch.tensor([1.0, 2.0, 3.0, 4.0]).reshape(1, 4, 1, 1).expand(1, 4, 3, 1)
    out = n_step_transitions(batch, 3, 0.5, [REWARD], [OBS, TERM])
    assert out[REWARD][0, :, 0, 0].tolist() == [1 + 0.5 * 2, 2, 3 + 0.5 * 4, 4]
    assert out[DISCOUNT_KEY][0, :, 0].tolist() == [0.25, 0.5, 0.25, 0.5]
    assert torch.equal(out[OBS][0], batch[OBS][0, [1, 1, 3, 3]])
    assert torch.equal(out["g", "observation"], batch["g", "observation"])  # s_t unchanged


@pytest.mark.parametrize(("n", "done_rate"), [(2, 0.2), (3, 0.3), (5, 0.1), (8, 0.0), (4, 1.0)])
def test_matches_a_per_step_loop(n, done_rate):
    batch = _batch(3, 9, done_rate, n)
    out = n_step_transitions(batch, n, 0.9, [REWARD], [OBS, TERM])
    reward, obs, term, discount = _loop_reference(batch, n, 0.9)
    torch.testing.assert_close(out[REWARD], reward)
    assert torch.equal(out[OBS], obs) and torch.equal(out[TERM], term)
    torch.testing.assert_close(out[DISCOUNT_KEY], discount)


def _maddpg(**algo):
    raw = {
        "scenario": {"name": "navigation"},
        "algo": {"name": "maddpg", "autocast": "none", "batch_size": 16, **algo},
    }
    torch.manual_seed(0)
    env = make_env("navigation", "perfect", num_envs=4, seed=0)
    return MADDPG(build_run_config(raw).algo, env, total_frames=1000), env


def test_the_loss_reads_the_discount():
    algo, env = _maddpg()
    with torch.no_grad():
        batch = env.rollout(6, algo.explore_policy, break_when_any_done=False).reshape(-1)
    plain = algo.loss(batch)
    with_gamma = algo.loss(batch.set(DISCOUNT_KEY, torch.full((*batch.shape, 1), algo.cfg.gamma)))
    for key in plain.keys():
        torch.testing.assert_close(with_gamma[key], plain[key], rtol=0, atol=0)
    cut = algo.loss(batch.set(DISCOUNT_KEY, torch.full((*batch.shape, 1), 0.0)))
    reward = batch["next", "speaker", "reward"].mean()  # no bootstrap: the target is r
    torch.testing.assert_close(cut["target_speaker"], reward)


def test_maddpg_stores_n_step_transitions_and_learns_from_them():
    one, _ = _maddpg()
    assert DISCOUNT_KEY not in one.keys  # one-step replay is what it was
    algo, env = _maddpg(n_steps=3)
    with torch.no_grad():
        batch = env.rollout(env.base_env.max_steps, algo.explore_policy, break_when_any_done=False)
    logs = algo.update(batch)
    stored = algo.buffer.storage._storage[: len(algo.buffer)]
    gamma = algo.cfg.gamma
    # every step but the batch's last two sees 3 steps ahead (navigation has no early ends here)
    expected = torch.full(batch.shape, gamma**3)
    expected[:, -2], expected[:, -1] = gamma**2, gamma
    assert not batch["next", "done"][:, :-1].any()
    torch.testing.assert_close(stored[DISCOUNT_KEY].reshape(batch.shape), expected)
    assert logs and all(torch.isfinite(torch.tensor(v)) for v in logs.values())
