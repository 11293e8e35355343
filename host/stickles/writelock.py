"""One writer per results file: an exclusive `flock` on `FILE.lock`.

The lock is taken without waiting: a second writer (another `stickles evolve
--out`, `--resume` or `sweep run` on the same file) is refused at once with
the holder's pid, host and start time, which the holder writes into the lock
file. The kernel drops a dead process's lock with its file descriptors, so a
killed writer never blocks the next one; the lock file is removed on release
(a holder checks, after locking, that the path still names the file it
locked, so removal cannot let two writers in). Readers take no lock: SQLite's
own locking keeps what they read consistent. `live_holder(store)` tells a
reader, without touching the lock, whether a live process holds it (a
killed writer's lock file stays, naming a process that is gone).
"""

import fcntl
import os
import socket
import time
from pathlib import Path

from .errors import StickleError
from .store import now

SUFFIX = ".lock"


def lock_path(store: Path) -> Path:
    """The lock file of a results file: `run.db` -> `run.db.lock`."""
    return store.with_name(store.name + SUFFIX)


def _holder(path: Path) -> str:
    """Who holds the lock, as its file says ('pid 12 on host h since t')."""
    for _ in range(20):  # the holder writes its line just after locking
        try:
            text = path.read_text(encoding="utf-8", errors="replace").strip()
        except OSError:
            text = ""
        if text:
            return text
        time.sleep(0.01)
    return "another process"


def live_holder(store: str | Path) -> str | None:
    """Who holds the store's write lock ('pid 12 on host h since t'), or None
    when nobody does: no lock file, or one naming a process of this host
    that is gone. A holder on another host is taken to be alive. Reads the
    lock file only."""
    path = lock_path(Path(store))
    try:
        text = path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return None
    words = text.split()
    if len(words) < 5 or words[0] != "pid" or not words[1].isdigit():
        return text or None  # being written by a holder that just locked
    if words[4] != socket.gethostname():
        return text
    try:
        os.kill(int(words[1]), 0)
    except ProcessLookupError:
        return None
    except PermissionError:  # alive, another user's
        return text
    return text


class WriterLock:
    """`with WriterLock(store_path):` holds the store's write lock."""

    def __init__(self, store: str | Path):
        self.store = Path(store)
        self.path = lock_path(self.store)
        self.fd: int | None = None

    def acquire(self) -> "WriterLock":
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise StickleError(
                    f"{self.store}: cannot create its lock file {self.path} "
                    f"({e.strerror})"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise StickleError(
                    f"{self.store} is being written by {_holder(self.path)}: "
                    "one writer at a time (wait for it, or stop it)"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # removed by its last holder meanwhile: lock anew
        text = f"pid {os.getpid()} on host {socket.gethostname()} since {now()}\n"
        os.ftruncate(fd, 0)
        os.pwrite(fd, text.encode(), 0)
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> "WriterLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
