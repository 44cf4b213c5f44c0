"""The compiled step kernels (``compile_kernels: true``, the default) give the eager results."""

import pytest
import torch

from marine_rl.dynamics.mmg import MMG, initial_state
from marine_rl.dynamics.params import ShipParams
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv


@pytest.fixture
def compiling(monkeypatch):
    monkeypatch.setenv("MARINE_RL_COMPILE", "1")


def _rollout(cls, compile_kernels: bool, **kwargs):
    env = cls(num_envs=6, seed=3, compile_kernels=compile_kernels, **kwargs)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    out = []
    for _ in range(45):  # past the first episode ends (40 steps at most): resets included
        for group in env.group_sizes:
            shape = env.full_action_spec[group, "action"].shape
            td.set((group, "action"), torch.rand(shape, generator=g) * 2 - 1)
        step, td = env.step_and_maybe_reset(td)
        out.append(step.exclude("next").update({"next": step["next"]}).clone())
    return torch.stack(out)


@pytest.mark.parametrize(
    "cls, kwargs",
    [(ShipCollisionEnv, {}), (ShipCollisionEnv, {"n_ships": 3}), (ShipNavigationEnv, {})],
)
def test_compiled_and_eager_steps_agree(compiling, cls, kwargs):
    eager, compiled = _rollout(cls, False, **kwargs), _rollout(cls, True, **kwargs)
    assert bool(eager["next", "done"].any())  # resets happened
    for key in eager.keys(True, True):
        # float32 over 45 control steps: fused kernels reorder a few float operations
        torch.testing.assert_close(compiled[key], eager[key], rtol=1e-4, atol=1e-4, msg=str(key))


def test_compiled_and_eager_physics_agree(compiling):
    params = ShipParams.load("usv7")
    eager, fused = MMG(params, dt=1.5), MMG(params, dt=1.5, compile=True)
    state = initial_state((8, 3), u=1.0, n=10.0).movedim(-1, 0).contiguous()
    rudder = torch.linspace(-0.6, 0.6, 24).view(8, 3)
    a = b = state
    for _ in range(20):  # 80 s of manoeuvring
        a, b = eager.advance(a, rudder, state[7], 4.0), fused.advance(b, rudder, state[7], 4.0)
    torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-4)
