"""Checkpoints: the training state, small and atomic, and the replay buffer beside it.

``checkpoint.pt`` is a ``torch.save`` of plain containers (dicts, lists, numbers, strings,
tensors), so it loads with ``torch.load(weights_only=True)``: no code runs on load. It holds the
algorithm state (weights, target networks, optimisers, exploration noise), the RNG states (torch,
env, channel), the counters, the resolved config and, under ``"buffer"``, where the replay buffer
is: a directory ``buffer-<frames>/`` with the filled part of the buffer in slot order (a memmap
TensorDict, so its size follows the frames stored) and the writer's state (cursor, write count),
so a resumed run writes where the interrupted one would have, also after the buffer wrapped.

Writes are ordered so that a crash at any moment leaves the last checkpoint loadable: the buffer
directory is written under a temporary name and renamed, then the training state is written to a
temporary file, fsynced and renamed over ``checkpoint.pt``, and only then are older buffer
directories removed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict
from torchrl.data import ReplayBuffer

from marine_rl.errors import ConfigError

CHECKPOINT_NAME = "checkpoint.pt"
BEST_NAME = "best.pt"  # the policy of the best training-time evaluation (experiment.keep_best)
FORMAT_VERSION = 2
READABLE_FORMATS = (1, 2)  # 1: the replay buffer inside the file (the shipped models: none)
BUFFER_PREFIX = "buffer-"


def _tmp(path: Path) -> Path:
    """A temporary name beside ``path`` that no other process uses."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path`` atomically (temporary file, fsync, rename)."""
    path = Path(path)
    tmp = _tmp(path)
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
    if not isinstance(data, dict) or data.get("format") not in READABLE_FORMATS:
        raise ConfigError(f"checkpoint {str(path)!r} is not a marine_rl checkpoint")
    if "config" not in data:
        raise ConfigError(f"checkpoint {str(path)!r} is not a marine_rl checkpoint")
    return data


def save_buffer(run_dir: Path, buffer: ReplayBuffer, frames: int) -> dict[str, Any] | None:
    """Write the filled part of ``buffer`` to ``run_dir/buffer-<frames>/``; return what the
    training state records of it (None for an empty buffer)."""
    size = len(buffer)
    if size == 0:
        return None
    final = Path(run_dir) / f"{BUFFER_PREFIX}{frames}"
    tmp = _tmp(final)
    shutil.rmtree(tmp, ignore_errors=True)
    buffer.storage[:size].memmap(tmp)
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return {"dir": final.name, "size": size, "writer": dict(buffer._writer.state_dict())}


def load_buffer(run_dir: Path, buffer: ReplayBuffer, meta: dict[str, Any]) -> None:
    """Refill an empty ``buffer`` from :func:`save_buffer`'s record, slots and cursor included."""
    if "data" in meta:  # format 1: the rows inside the checkpoint, no writer state
        data = TensorDict.from_dict(meta["data"], batch_size=[meta["size"]])
        writer = {"_cursor": meta["size"] % buffer.storage.max_size, "_write_count": meta["size"]}
    else:
        folder = Path(run_dir) / meta["dir"]
        if not folder.is_dir():
            raise ConfigError(f"replay buffer {str(folder)!r} of the checkpoint is missing")
        data, writer = TensorDict.load_memmap(folder).clone(), meta["writer"]
    buffer.storage.set(torch.arange(meta["size"]), data)
    buffer._writer.load_state_dict(writer)


def prune_buffers(run_dir: Path, keep: str | None) -> None:
    """Remove the buffer directories (and stale temporaries) other than ``keep``."""
    for folder in Path(run_dir).glob(f"*{BUFFER_PREFIX}*"):
        if folder.is_dir() and folder.name != keep:
            shutil.rmtree(folder, ignore_errors=True)
