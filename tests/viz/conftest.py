"""One PID episode per ship env, shared by the viz tests."""

from __future__ import annotations

import pytest

from marine_rl.algos import PIDPolicy
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv
from marine_rl.viz import episode_from_env

ENVS = {"navigation": ShipNavigationEnv, "collision": ShipCollisionEnv}


@pytest.fixture(scope="module", params=list(ENVS))
def episode(request):
    """``(scenario name, rollout [1, T], extras)`` of one PID episode, seed 1."""
    env = ENVS[request.param](num_envs=1, seed=1)
    rollout, extras = episode_from_env(env, PIDPolicy(env))
    return request.param, rollout, extras
