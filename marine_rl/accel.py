"""Compiled kernels with an eager fallback: :func:`compiled`.

The hot, pure tensor functions of the envs (the MMG integration, each scenario's post-physics
step) run through ``torch.compile``: Inductor fuses each into a few vectorised loops. The compiled
code is cached by Inductor on disk, so a later process pays only the tracing. Where compiling is
impossible (no C++ compiler, a device without a backend) the first call warns once and the
function runs eagerly: the same results within float tolerance
(``tests/dynamics/test_compiled.py``).
``MARINE_RL_COMPILE=0`` turns compilation off for the whole process.
"""

from __future__ import annotations

import functools
import os
import warnings
from collections.abc import Callable
from typing import TypeVar

import torch
from torch._dynamo.exc import BackendCompilerFailed
from torch._inductor.exc import InductorError

F = TypeVar("F", bound=Callable)

_COMPILE_FAILURES = (BackendCompilerFailed, InductorError)


def compile_enabled() -> bool:
    """Whether :func:`compiled` compiles (``MARINE_RL_COMPILE`` is not ``0``)."""
    return os.environ.get("MARINE_RL_COMPILE", "1") != "0"


def compiled(fn: F, *, cpp_wrapper: bool = False) -> F:
    """``fn`` under ``torch.compile(fullgraph=True)``, falling back to ``fn`` itself when the
    compiler fails (one warning per function). Dynamo keys its cache on ``fn``'s code, so every
    wrapper of the same function shares the compiled kernels.

    ``cpp_wrapper``: Inductor writes the code around the kernels (buffer allocation, kernel
    launches) in C++ instead of Python, which halves the time of a call on tiny inputs (the
    fused step of one env) for a few more seconds of compiling.
    """
    if not compile_enabled():
        return fn
    options = {"cpp_wrapper": True} if cpp_wrapper else None
    kernel = torch.compile(fn, fullgraph=True, options=options)
    failed: list[BaseException] = []

    @functools.wraps(fn)
    def call(*args, **kwargs):
        if not failed:
            try:
                return kernel(*args, **kwargs)
            except _COMPILE_FAILURES as exc:
                failed.append(exc)
                warnings.warn(
                    f"torch.compile of {fn.__qualname__} failed ({type(exc).__name__}: "
                    f"{str(exc).splitlines()[0][:200]}); running it eagerly",
                    RuntimeWarning,
                    stacklevel=2,
                )
        return fn(*args, **kwargs)

    return call
