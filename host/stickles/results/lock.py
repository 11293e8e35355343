"""One writer per results file: an exclusive lock on `FILE.lock`.

The lock is taken without waiting: a second writer (another `stickles evolve
--out`, `--resume` or `sweep run` on the same file) is refused at once with
the holder's pid, host and start time, which the holder writes into the lock
file. The operating system drops a dead process's lock with its file
descriptors, so a killed writer never blocks the next one; the lock file is
removed on release (a holder checks, after locking, that the path still names
the file it locked, so removal cannot let two writers in). Readers take no
lock: SQLite's own locking keeps what they read consistent.

The lock itself is the first of these the platform has: `fcntl.flock`
(Linux, macOS, the BSDs), `msvcrt.locking` (Windows; one byte far past the
holder's line, so the line stays readable), `os.lockf` (POSIX record locks,
where `fcntl` is missing). Record locks belong to a process rather than to a
descriptor, so a process also refuses its own second lock on a file.

The lock file is the lock's own: it is created exclusively, never through a
symbolic link (`O_NOFOLLOW`, and a link is refused), and never truncated. A
lock file left by a killed writer is removed and created anew, but only if it
is a plain, singly linked file holding nothing but a holder's line; anything
else under that name is refused untouched.

`live_holder(store)` tells a reader, without touching the lock, whether a
live process holds it: a killed writer's lock file stays, naming a process
that is gone.
"""

import os
import socket
import stat
import time
from pathlib import Path
from typing import Any

from ..errors import StickleError
from ..ranges import typed_whole
from .values import now

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]
try:
    import msvcrt
except ImportError:  # everywhere else
    msvcrt = None  # type: ignore[assignment]

SUFFIX = ".lock"
_FAR = 1 << 30  # msvcrt: the locked byte's offset, past any holder's line
_HELD: dict[tuple[int, int, str], str] = {}  # (folder's device, inode, name):
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)  # the line of a lock this process holds
_BINARY = getattr(os, "O_BINARY", 0)


def _flock(fd: int, take: bool) -> bool:
    if not take:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _msvcrt(fd: int, take: bool) -> bool:
    m: Any = msvcrt  # its names exist on Windows only
    os.lseek(fd, _FAR, os.SEEK_SET)
    try:
        m.locking(fd, m.LK_NBLCK if take else m.LK_UNLCK, 1)
    except OSError:
        return False
    finally:
        os.lseek(fd, 0, os.SEEK_SET)
    return True


def _lockf(fd: int, take: bool) -> bool:
    try:
        os.lockf(fd, os.F_TLOCK if take else os.F_ULOCK, 0)
    except (BlockingIOError, PermissionError):
        return False
    return True


def primitive():
    """The platform's lock: fn(fd, take) -> whether it was taken (or let go)."""
    if fcntl is not None:
        return _flock
    if msvcrt is not None:
        return _msvcrt
    if hasattr(os, "lockf"):
        return _lockf
    raise StickleError("this platform offers no file lock (fcntl, msvcrt or lockf)")


def lock_path(store: Path) -> Path:
    """The lock file of a results file: `run.db` -> `run.db.lock`."""
    return store.with_name(store.name + SUFFIX)


def _holder(path: Path) -> str:
    """Who holds the lock, as its file says ('pid 12 on host h since t')."""
    for _ in range(20):  # the holder writes its line just after locking
        text = _line(path)
        if text:
            return text
        time.sleep(0.01)
    return "another process"


def _line(path: Path) -> str:
    """The lock file's text (at most one holder's line), '' if unreadable."""
    try:
        fd = os.open(path, os.O_RDONLY | _NOFOLLOW | _BINARY)
    except OSError:
        return ""
    try:
        return _text(fd)
    finally:
        os.close(fd)


def _text(fd: int) -> str:
    """The first 4 KiB of an open file as text ('' if unreadable); read
    through the descriptor, since closing another descriptor of the file
    would drop a record lock."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        return os.read(fd, 4096).decode("utf-8", errors="replace").strip()
    except OSError:
        return ""


def _is_lock_line(text: str) -> bool:
    return text == "" or (text.startswith("pid ") and "\n" not in text)


def live_holder(store: str | Path) -> str | None:
    """Who holds the store's write lock ('pid 12 on host h since t'), or None
    when nobody does: no lock file, or one naming a process of this host
    that is gone. A holder on another host is taken to be alive. Reads the
    lock file only."""
    text = _line(lock_path(Path(store)))
    words = text.split()
    pid = typed_whole(words[1]) if len(words) >= 5 and words[0] == "pid" else None
    if pid is None:
        return text or None  # a holder that has just locked writes its line
    if words[4] != socket.gethostname():
        return text
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:  # alive, another user's
        return text
    except OSError:  # a platform that cannot ask: taken to be alive
        return text
    return text


class WriterLock:
    """`with WriterLock(store_path):` holds the store's write lock."""

    def __init__(self, store: str | Path):
        self.store = Path(store)
        self.path = lock_path(self.store)
        self.fd: int | None = None
        self._key: tuple[int, int, str] | None = None
        self._lock = primitive()

    def _refuse(self, why: str) -> StickleError:
        return StickleError(f"{self.store}: its lock file {self.path} {why}")

    def _busy(self, holder: str | None = None) -> StickleError:
        return StickleError(
            f"{self.store} is being written by {holder or _holder(self.path)}: "
            "one writer at a time (wait for it, or stop it)"
        )

    def _open(self) -> tuple[int, bool]:
        """(descriptor, whether this call created the file)."""
        flags = os.O_RDWR | _NOFOLLOW | _BINARY
        if os.path.islink(self.path):
            raise self._refuse("is a symbolic link: remove it (it is not a lock)")
        try:
            return os.open(self.path, flags | os.O_CREAT | os.O_EXCL, 0o644), True
        except FileExistsError:
            pass
        except OSError as e:
            raise self._refuse(f"cannot be created ({e.strerror})") from None
        try:
            fd = os.open(self.path, flags)
        except FileNotFoundError:
            return self._open()  # removed by its holder meanwhile
        except OSError as e:
            raise self._refuse(f"cannot be opened ({e.strerror})") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            os.close(fd)
            raise self._refuse("is not a plain file of its own: remove it")
        return fd, False

    def acquire(self) -> "WriterLock":
        try:
            folder = os.stat(self.path.parent)
        except OSError as e:
            raise self._refuse(f"cannot be created ({e.strerror})") from None
        key = (folder.st_dev, folder.st_ino, self.path.name)
        if key in _HELD:  # record locks cannot refuse their own process
            raise self._busy(_HELD[key])
        while True:
            fd, created = self._open()
            if not self._lock(fd, True):
                os.close(fd)
                raise self._busy()
            try:
                same = os.path.samestat(os.fstat(fd), os.lstat(self.path))
            except FileNotFoundError:
                same = False
            if same and created:
                break
            if same:  # a killed writer's file: replace it, never rewrite it
                if not _is_lock_line(_text(fd)):
                    self._let_go(fd)
                    raise self._refuse("holds something else: move it away")
                self._discard(fd)
                continue
            self._let_go(fd)  # removed by its last holder meanwhile: lock anew
        text = f"pid {os.getpid()} on host {socket.gethostname()} since {now()}"
        os.write(fd, (text + "\n").encode())
        self.fd, self._key = fd, key
        _HELD[key] = text
        return self

    def _let_go(self, fd: int) -> None:
        self._lock(fd, False)
        os.close(fd)

    def _discard(self, fd: int) -> None:
        """Remove the locked file at the lock's path and let go of it (on
        Windows an open file cannot be removed: it is closed first)."""
        if os.name == "nt":
            self._let_go(fd)
        try:
            os.unlink(self.path)
        except OSError:
            pass  # gone already, or a read-only folder: the next writer retries
        if os.name != "nt":
            self._let_go(fd)

    def release(self) -> None:
        if self.fd is None:
            return
        self._discard(self.fd)
        if self._key is not None:
            _HELD.pop(self._key, None)
        self.fd = self._key = None

    def __enter__(self) -> "WriterLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
