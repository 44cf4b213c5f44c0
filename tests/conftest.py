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
