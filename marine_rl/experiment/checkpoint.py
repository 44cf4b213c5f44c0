"""Checkpoints: everything to resume a run, written atomically, read without pickle.

A checkpoint is a ``torch.save`` of plain containers (dicts, lists, numbers, strings, tensors),
so it loads with ``torch.load(weights_only=True)``: no code runs on load. It holds the algorithm
state (weights, target networks, optimisers, exploration noise), the replay buffer contents,
the RNG states (torch, env, channel), the counters and the resolved config.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from marine_rl.errors import ConfigError

CHECKPOINT_NAME = "checkpoint.pt"
BEST_NAME = "best.pt"  # the policy of the best training-time evaluation (experiment.keep_best)
FORMAT_VERSION = 1


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` atomically (temporary file, fsync, rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save({"format": FORMAT_VERSION, **payload}, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path, map_location: str = "cpu") -> dict[str, Any]:
    """Read a checkpoint; a missing or foreign file raises :class:`ConfigError`."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.is_file():
        raise ConfigError(f"checkpoint {str(path)!r} does not exist")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # unreadable or not ours: one line, no traceback
        raise ConfigError(
            f"checkpoint {str(path)!r} cannot be read: {type(err).__name__}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION or "config" not in data:
        raise ConfigError(f"checkpoint {str(path)!r} is not a marine_rl checkpoint")
    return data
