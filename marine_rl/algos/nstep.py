"""n-step transitions for off-policy replay (``algo.n_steps``): Sutton's n-step TD targets.

A collected batch ``[E, T]`` (E envs, T consecutive steps each) becomes, per (env, t), the
transition from s_t over the next m ≤ n steps: the discounted reward sum
R = Σ_{k<m} γ^k r_{t+k}, the ``"next"`` entries (observations, flags) of step t + m − 1, and
``("next", "discount")`` = γ^m, so the target is y = R + γ^m (1 − terminated) Q′(s_{t+m}, ·).
m stops short of n where the episode ends (``("next", "done")``, terminated or truncated: a
truncated episode still bootstraps from its last observation) or the batch does (its last
steps have no later ones here; they bootstrap early, no bias, only a shorter horizon). Nothing
carries over between batches, so a resumed run needs no state. With n = 1 this is the one-step
transition itself; the callers leave the batch untouched then. Like TorchRL's ``MultiStep``
postproc, but for multi-agent keys (rewards ``[E, T, n_g, 1]`` nested per group, the episode
flags at the root) and with the discount as an entry instead of a step count.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase

DISCOUNT_KEY = ("next", "discount")


def _time_shift(x: torch.Tensor, k: int, fill) -> torch.Tensor:
    """``x[:, t + k]`` along dim 1 (time), ``fill`` past the end."""
    if k == 0:
        return x
    pad = torch.full_like(x[:, :k], fill)
    return torch.cat([x[:, k:], pad], dim=1)


def n_step_transitions(
    batch: TensorDictBase,
    n: int,
    gamma: float,
    reward_keys: Sequence,
    next_keys: Sequence,
) -> TensorDictBase:
    """``batch`` ``[E, T]`` with its ``reward_keys`` summed over up to ``n`` steps, its
    ``next_keys`` taken from the last of them and :data:`DISCOUNT_KEY` ``[E, T, 1]`` = γ^m
    added (a new TensorDict; ``batch`` is not modified)."""
    done = batch.get(("next", "done")).reshape(batch.shape)  # [E, T]
    time = batch.shape[1]
    out = batch.clone(recurse=False)
    rewards = {key: batch.get(key) for key in reward_keys}
    sums = dict(rewards)
    steps = torch.ones(batch.shape, dtype=torch.long, device=done.device)
    extends = torch.ones_like(done)  # the transition from t still runs at t + k
    for k in range(1, min(n, time)):
        extends = extends & ~_time_shift(done, k - 1, True)
        extends = extends & _time_shift(torch.ones_like(done), k, False)
        steps = steps + extends
        for key, r in rewards.items():
            weight = extends.to(r.dtype).reshape(*batch.shape, *(1,) * (r.dim() - 2))
            sums[key] = sums[key] + gamma**k * weight * _time_shift(r, k, 0.0)
    for key, r in sums.items():
        out.set(key, r)
    last = torch.arange(time, device=done.device) + steps - 1  # [E, T]
    for key in next_keys:
        value = batch.get(key)
        index = last.reshape(*batch.shape, *(1,) * (value.dim() - 2)).expand_as(value)
        out.set(key, value.gather(1, index))
    discount = torch.full(batch.shape, gamma, device=done.device).pow(steps)
    out.set(DISCOUNT_KEY, discount.unsqueeze(-1))
    return out
