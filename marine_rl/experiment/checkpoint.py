"""Checkpoints: the training state, small and atomic, and the replay buffer beside it.

``checkpoint.pt`` is a ``torch.save`` of plain containers (dicts, lists, numbers, strings,
tensors), so it loads with ``torch.load(weights_only=True)``: no code runs on load. It holds the
algorithm state (weights, target networks, optimisers, exploration noise), the RNG states (torch,
env, channel), the counters, the resolved config and, under ``"buffer"``, where the replay buffer
is: the directory ``buffer/`` with the filled part of the buffer in slot order, in chunks of
memmap TensorDicts (its size follows the frames stored; a checkpoint writes only the chunks
written since the last one), and the writer's state (cursor, write count), so a resumed run
writes where the interrupted one would have, also after the buffer wrapped.

Writes are ordered so that a crash at any moment leaves the last checkpoint loadable: new chunks
are written under temporary names and renamed (never over a chunk the current checkpoint names),
then the training state is written to a temporary file, fsynced and renamed over
``checkpoint.pt``, and only then are the chunks it no longer names removed.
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
BUFFER_DIR = "buffer"
CHUNK_ROWS = 16_384  # replay-buffer slots per file (a checkpoint writes only the changed ones)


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


def _dirty_chunks(buffer: ReplayBuffer, written: int) -> set[int]:
    """Chunks holding the slots of the last ``written`` writes (the writer goes round robin)."""
    capacity, cursor = buffer.storage.max_size, buffer._writer.state_dict()["_cursor"]
    written = min(written, capacity)
    start = (cursor - written) % capacity
    spans = [(start, min(start + written, capacity))]
    if start + written > capacity:
        spans.append((0, start + written - capacity))
    return {i for a, b in spans if b > a for i in range(a // CHUNK_ROWS, (b - 1) // CHUNK_ROWS + 1)}


def save_buffer(
    run_dir: Path, buffer: ReplayBuffer, previous: dict[str, Any] | None = None
) -> dict[str, Any] | None:
    """Write the filled part of ``buffer`` under ``run_dir/buffer/`` and return what the
    training state records of it (None for an empty buffer).

    The rows are kept in chunks of :data:`CHUNK_ROWS` slots, one memmap directory each
    (``chunk-<index>-<writes>``, with the writer's count at that save). With ``previous`` (the
    record of the last save of this buffer) only the chunks written since are written again,
    under new names; the others carry over.
    """
    size = len(buffer)
    if size == 0:
        return None
    writer = dict(buffer._writer.state_dict())
    chunks = dict(previous["chunks"]) if previous and "chunks" in previous else {}
    done = previous["writer"]["_write_count"] if chunks else 0
    dirty = _dirty_chunks(buffer, writer["_write_count"] - done)
    dirty |= {i for i in range(-(-size // CHUNK_ROWS)) if i not in chunks}
    folder = Path(run_dir) / BUFFER_DIR
    folder.mkdir(exist_ok=True)
    for i in sorted(dirty):
        final = folder / f"chunk-{i}-{writer['_write_count']}"
        tmp = _tmp(final)
        shutil.rmtree(tmp, ignore_errors=True)
        buffer.storage[i * CHUNK_ROWS : min((i + 1) * CHUNK_ROWS, size)].memmap(tmp)
        shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)
        chunks[i] = final.name
    return {"dir": BUFFER_DIR, "size": size, "writer": writer, "chunks": chunks}


def load_buffer(run_dir: Path, buffer: ReplayBuffer, meta: dict[str, Any]) -> None:
    """Refill an empty ``buffer`` from :func:`save_buffer`'s record, slots and cursor included."""
    if "data" in meta:  # format 1: the rows inside the checkpoint, no writer state
        data = TensorDict.from_dict(meta["data"], batch_size=[meta["size"]])
        buffer.storage.set(torch.arange(meta["size"]), data)
        writer = {"_cursor": meta["size"] % buffer.storage.max_size, "_write_count": meta["size"]}
    else:
        capacity = buffer.storage.max_size
        if meta["size"] > capacity:
            raise ConfigError(
                f"the checkpoint's replay buffer holds {meta['size']} transitions, more than this "
                f"run keeps ({capacity}): raise experiment.frames or algo.buffer_size"
            )
        for index, name in sorted(meta["chunks"].items()):
            path = Path(run_dir) / meta["dir"] / name
            if not path.is_dir():
                raise ConfigError(f"replay buffer part {str(path)!r} of the checkpoint is missing")
            data = TensorDict.load_memmap(path).clone()
            start = int(index) * CHUNK_ROWS
            buffer.storage.set(torch.arange(start, start + data.shape[0]), data)
        writer = dict(meta["writer"])
        if writer["_write_count"] == meta["size"]:  # never wrapped: the next slot is the next row
            writer["_cursor"] = meta["size"] % capacity
    buffer._writer.load_state_dict(writer)


def prune_buffers(run_dir: Path, meta: dict[str, Any] | None) -> None:
    """Remove the buffer chunks (and stale temporaries) that ``meta`` does not name."""
    keep = set(meta["chunks"].values()) if meta else set()
    folder = Path(run_dir) / BUFFER_DIR
    for part in folder.iterdir() if folder.is_dir() else []:
        if part.name not in keep:
            shutil.rmtree(part, ignore_errors=True)
