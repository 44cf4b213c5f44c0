"""The compiled step kernels (``compile_kernels: true``, the default) give the eager results, and
the fused step (small batches) the split one's."""

import pytest
import torch

from marine_rl.dynamics.mmg import MMG, initial_state
from marine_rl.dynamics.params import ShipParams
from marine_rl.envs.collision import ShipCollisionEnv
from marine_rl.envs.navigation import ShipNavigationEnv


@pytest.fixture
def compiling(monkeypatch):
    """Compiling on, from an empty Dynamo cache: each test's kernels compile for its own static
    shapes (a second shape of a cached kernel would recompile it with dynamic shapes: the
    three-ship case took 186 s that way in CI, 134 s from an empty cache on a busier machine)."""
    monkeypatch.setenv("MARINE_RL_COMPILE", "1")
    torch._dynamo.reset()
    yield
    torch._dynamo.reset()


def _rollout(cls, compile_kernels: bool, fused: bool = True, **kwargs):
    env = cls(num_envs=6, seed=3, compile_kernels=compile_kernels, **kwargs)
    assert env.fused_step  # 6 envs: the fused step is the default
    env.fused_step = fused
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
    [
        (ShipCollisionEnv, {"n_ships": 3}),  # the fused step, the ring sampler's restart
        (ShipNavigationEnv, {}),
        (ShipCollisionEnv, {"fused": False}),  # the split step of large batches, two ships
    ],
)
def test_compiled_and_eager_steps_agree(compiling, cls, kwargs):
    eager, compiled = _rollout(cls, False, **kwargs), _rollout(cls, True, **kwargs)
    assert bool(eager["next", "done"].any())  # resets happened
    for key in eager.keys(True, True):
        # float32 over 45 control steps: fused kernels reorder a few float operations
        torch.testing.assert_close(compiled[key], eager[key], rtol=1e-4, atol=1e-4, msg=str(key))


@pytest.mark.parametrize(
    "cls, kwargs",
    [
        (ShipCollisionEnv, {}),
        (ShipCollisionEnv, {"n_ships": 3, "cooperative": False}),  # stand-on ships hold
        (ShipNavigationEnv, {"n_ships": 2}),
    ],
)
def test_fused_and_split_steps_are_the_same_step(cls, kwargs):
    fused, split = _rollout(cls, False, True, **kwargs), _rollout(cls, False, False, **kwargs)
    assert bool(split["next", "done"].any())
    for key in split.keys(True, True):
        assert torch.equal(fused[key], split[key]), key


def test_large_batches_take_the_split_step():
    assert not ShipCollisionEnv(num_envs=129).fused_step  # 258 ships > FUSED_STEP_MAX_SHIPS
    assert ShipCollisionEnv(num_envs=128).fused_step


def test_compiled_and_eager_physics_agree(compiling):
    params = ShipParams.load("usv7")
    eager, fused = MMG(params, dt=1.5), MMG(params, dt=1.5, compile=True)
    state = initial_state((8, 3), u=1.0, n=10.0).movedim(-1, 0).contiguous()
    rudder = torch.linspace(-0.6, 0.6, 24).view(8, 3)
    a = b = state
    for _ in range(20):  # 80 s of manoeuvring
        a, b = eager.advance(a, rudder, state[7], 4.0), fused.advance(b, rudder, state[7], 4.0)
    torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-4)
