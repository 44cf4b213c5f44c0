"""The one interface every algorithm implements, and the factory that builds one by name."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import ReplayBuffer

from marine_rl.config.registry import get_algorithm


@runtime_checkable
class Algorithm(Protocol):
    """What the experiment loop needs of an algorithm.

    ``policy`` acts deterministically (evaluation); ``explore_policy`` is what the collector runs;
    ``trainable`` is False for a baseline with nothing to learn (the run only evaluates);
    ``buffer`` is the replay buffer (None for on-policy algorithms), checkpointed apart from
    ``state_dict`` (weights, targets, optimisers, exploration state, counters).
    """

    trainable: bool
    policy: TensorDictModuleBase
    explore_policy: TensorDictModuleBase
    buffer: ReplayBuffer | None

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Learn from one collected batch ``[num_envs, T]``; return scalar logs."""
        ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


def make_algo(cfg: Any, env, total_frames: int, device: str = "cpu") -> Algorithm:
    """The algorithm of the resolved config ``cfg`` (``cfg.name`` names its registry entry)."""
    return get_algorithm(cfg.name).algo_class()(cfg, env, total_frames, device)
