"""One process at a time on a data directory: an advisory ``flock`` on ``<data_dir>/.lock``.

``pcan serve`` holds it while it runs and ``pcan reindex`` while it rewrites descriptors, so an
offline reindex refuses the data directory of a live service (which would keep serving one
model's vectors against a catalog holding another's) and a service refuses to start on a
directory being reindexed. The kernel drops the lock when its process dies (kill -9 included),
so a stale lock file never blocks anything.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from service.errors import PcanError

LOCK_FILE = ".lock"


class DataDirBusy(PcanError):
    type = "data-dir-busy"
    title = "Data directory in use"
    status = 503


class DataDirLock:
    """An exclusive, non-blocking lock on a data directory (a context manager)."""

    def __init__(self, data_dir: str | Path, holder: str) -> None:
        self.path = Path(data_dir) / LOCK_FILE
        self.holder = holder
        self._fd: int | None = None

    def acquire(self) -> DataDirLock:
        """Take the lock or raise DataDirBusy naming who holds it."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                who = os.read(fd, 200).decode("utf-8", "replace").strip() or "another process"
            finally:
                os.close(fd)
            raise DataDirBusy(
                f"data directory {self.path.parent} is in use by {who}; stop it first"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{self.holder} (pid {os.getpid()})".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> DataDirLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
