"""The compiled physics path (``compile_physics: true``) gives the eager trajectories."""

import torch

from marine_rl.envs.collision import ShipCollisionEnv


def _rollout(compile_physics: bool) -> torch.Tensor:
    env = ShipCollisionEnv(num_envs=6, seed=3, compile_physics=compile_physics)
    env.set_seed(3)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    states = []
    for _ in range(12):
        action = torch.rand(env.full_action_spec["ships", "action"].shape, generator=g) * 2 - 1
        td.set(("ships", "action"), action)
        td = env.step_and_maybe_reset(td)[1]
        states.append(env.ship_state.clone())
    return torch.stack(states)


def test_compiled_and_eager_physics_give_the_same_trajectories():
    eager, compiled = _rollout(False), _rollout(True)
    # float32 over 12 control steps (48 s): fused kernels reorder a few float operations
    torch.testing.assert_close(compiled, eager, rtol=1e-4, atol=1e-4)
