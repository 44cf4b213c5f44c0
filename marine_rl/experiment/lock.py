"""One run per directory: an advisory lock that a second process respects.

The lock is ``fcntl.flock`` on ``<run dir>/.lock``, held for the life of the run. The kernel
releases it when the process ends, however it ends (``kill -9`` included), so a dead run never
leaves its directory stuck; the file keeps the holder's pid and command line for the message a
second process gets.
"""

from __future__ import annotations

import fcntl
import os
import sys
from pathlib import Path

from marine_rl.errors import ConfigError

LOCK_NAME = ".lock"


class RunLock:
    """``with RunLock(run_dir):`` — or :meth:`acquire` / :meth:`release`."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> RunLock:
        """Take the lock, or raise :class:`ConfigError` naming the process that holds it."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = self.path.read_text().strip() or "another process"
            os.close(fd)
            raise ConfigError(
                f"experiment.output_dir={str(self.path.parent)!r} is in use by {holder}: "
                "wait for it to finish or choose another experiment.output_dir"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} ({' '.join(sys.argv)[:200]})\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
