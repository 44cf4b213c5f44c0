"""Shared test settings."""

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    """Small batched ops run on one thread: with two OpenMP threads on a busy 2-vCPU machine
    each op can stall for milliseconds (a rollout measured 70x slower). Results are identical."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(autouse=True, scope="session")
def eager_kernels():
    """Envs run their step kernels eagerly: a compile costs ~30 s per batch shape, and the tests
    build envs of many shapes. ``tests/dynamics/test_compiled.py`` checks the compiled path."""
    mp = pytest.MonkeyPatch()
    mp.setenv("MARINE_RL_COMPILE", "0")
    yield
    mp.undo()
