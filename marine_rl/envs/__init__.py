"""Environments: the ship scenarios as batched TorchRL envs, ``make_env``, and the MPE benchmark.

``ShipNavigationEnv`` and ``ShipCollisionEnv`` are native ``EnvBase`` classes; ``make_env``
builds any registered scenario with its channel and the standard transforms; the PettingZoo view
is :class:`marine_rl.envs.libs.pettingzoo.ShipParallelEnv`.
"""

from marine_rl.envs.base import ShipEnvBase
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.factory import make_env
from marine_rl.envs.navigation import ShipNavigationEnv

__all__ = ["ShipCollisionEnv", "ShipEnvBase", "ShipNavigationEnv", "make_env"]
