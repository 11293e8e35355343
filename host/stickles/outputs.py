"""Every path a command writes, checked before any work starts.

A file output must have the suffix of what is written (`.html`, `.gif` or
`.mp4`, `.png`/`.pdf`/`.svg`, `.npz`, `.csv`, `.parquet`, `.json`, `.db`),
must not be a folder, and must lie in a folder that exists (or can be created: missing
folders are made) and that this process can write in. An existing file is
replaced only if it is the same kind of output (its first bytes say so) or
with `--force`; a results file (SQLite) is never replaced, `--force` or not.
A run folder must be new or empty; a report folder is written into. Every
refusal is one `StickleError` line naming the option, the path and the reason.
"""

import fnmatch
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import StickleError

SQLITE = b"SQLite format 3\x00"

# suffix -> (what is written there, the first bytes such a file starts with)
KINDS: dict[str, tuple[str, tuple[bytes, ...]]] = {
    ".html": ("an HTML page", (b"<!DOCTYPE html", b"<!doctype html", b"<html")),
    ".gif": ("a GIF animation", (b"GIF87a", b"GIF89a")),
    ".mp4": ("an MP4 video", ()),  # bytes 4..8 are b"ftyp": see _same_kind
    ".png": ("a PNG image", (b"\x89PNG\r\n\x1a\n",)),
    ".pdf": ("a PDF figure", (b"%PDF",)),
    ".svg": ("an SVG figure", (b"<?xml", b"<svg")),
    ".npz": ("a trajectory (.npz)", (b"PK\x03\x04", b"PK\x05\x06")),
    ".csv": ("a CSV table", ()),  # text: no NUL byte, see _same_kind
    ".parquet": ("a Parquet table", (b"PAR1",)),
    ".json": ("a JSON report", (b"{", b"[")),
    ".db": ("a results file", (SQLITE,)),
}
PAGE = (".html",)
ANIMATION = (".gif", ".mp4")
FIGURE = (".png", ".pdf", ".svg")
TRAJECTORY = (".npz",)
REPORT = (".json",)
STORE = (".db",)


def _head(path: Path, n: int = 64) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(n)
    except OSError:
        return b""


def is_store(path: Path) -> bool:
    """Whether `path` is an SQLite file (a results file or another database)."""
    return _head(path).startswith(SQLITE)


def _same_kind(path: Path, suffix: str) -> bool:
    head = _head(path)
    if suffix == ".mp4":
        return head[4:8] == b"ftyp"
    if suffix == ".csv":
        return b"\x00" not in head
    return head.startswith(KINDS[suffix][1])


def _fail(option: str, path: Path, reason: str) -> None:
    raise StickleError(f"{option} {path}: {reason}")


def _writable_folder(option: str, path: Path, folder: Path) -> None:
    """`folder` (existing) accepts new files: permission bits, then a probe
    (an unnamed temporary file), which also catches read-only mounts and
    pseudo file systems where root's permission bits say yes."""
    if not os.access(folder, os.W_OK | os.X_OK):
        _fail(option, path, f"cannot write in the folder {folder} (permission denied)")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        _fail(option, path, f"cannot write in the folder {folder} ({e.strerror})")


def _check_parent(option: str, path: Path) -> None:
    """The nearest existing ancestor of `path` is a folder this process can
    write in (the missing folders below it are created when writing)."""
    folder = path.absolute().parent
    while not folder.exists() and folder != folder.parent:
        if folder.is_symlink():
            _fail(option, path, f"{folder} is a broken link")
        folder = folder.parent
    if not folder.is_dir():
        _fail(option, path, f"{folder} is a file, not a folder")
    _writable_folder(option, path, folder)


def _check_existing(option: str, path: Path, suffix: str, force: bool) -> None:
    if path.is_symlink() and not path.exists():
        _fail(option, path, "is a broken link")
    if not path.exists():
        return
    if path.is_dir():
        _fail(option, path, "is a folder: give a file name")
    if is_store(path):
        _fail(option, path, "is a results database: it is never overwritten")
    if not (force or _same_kind(path, suffix)):
        _fail(
            option,
            path,
            f"exists and is not {KINDS[suffix][0]}: give --force to replace it, "
            "or another name",
        )
    if not os.access(path, os.W_OK):
        _fail(option, path, "exists and cannot be replaced (permission denied)")


def check_file(
    path: str | Path,
    suffixes: tuple[str, ...],
    option: str = "--out",
    force: bool = False,
) -> Path:
    """`path` as a file output ending in one of `suffixes` (e.g. FIGURE), or
    a `StickleError` naming `option`, the path and the reason."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        kind = KINDS[suffixes[0]][0]
        if len(suffixes) > 1:
            kind = " or ".join(KINDS[s][0] for s in suffixes)
        _fail(
            option,
            path,
            f"the file written is {kind}: give a name ending in "
            f"{' or '.join(suffixes)}",
        )
    _check_existing(option, path, suffix, force)
    _check_parent(option, path)
    return path


def check_store(path: str | Path, option: str = "--db") -> Path:
    """`path` as a results file to create or add to (never to replace): a
    `.db` name, not a folder, writable where it exists."""
    path = Path(path)
    if path.suffix.lower() != ".db":
        _fail(option, path, "a results file needs a name ending in .db")
    if path.is_dir():
        _fail(option, path, "is a folder: give a file name ending in .db")
    if path.exists():
        if not os.access(path, os.R_OK | os.W_OK):
            _fail(option, path, "cannot be written (permission denied)")
        _writable_folder(option, path, path.absolute().parent)  # its journal
    else:
        _check_parent(option, path)
    return path


def check_folder(
    path: str | Path,
    option: str = "--out",
    replace: tuple[str, ...] = (),
    force: bool = False,
) -> Path:
    """`path` as a folder to write files into: not a file, writable where it
    exists (its ancestors where it does not). replace: name patterns (such as
    "*.png") of the files that will be written into it; each existing one
    must be replaceable as `check_file` says."""
    path = Path(path)
    if not path.exists():
        if path.is_symlink():
            _fail(option, path, "is a broken link")
        _check_parent(option, path)
        return path
    if not path.is_dir():
        _fail(option, path, "is a file, not a folder")
    _writable_folder(option, path, path)
    for entry in sorted(path.iterdir()):
        if any(fnmatch.fnmatch(entry.name, p) for p in replace):
            _check_existing(option, entry, entry.suffix.lower(), force)
    return path


def make_parents(path: Path, option: str = "--out") -> None:
    """Create the missing folders above `path` (checked before), one line if
    that fails all the same (a race, a full disk)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        _fail(option, path, f"cannot create its folder ({e.strerror})")


@contextmanager
def atomic(path: str | Path) -> Iterator[Path]:
    """`with atomic(out) as tmp:` write to `tmp` (a hidden name beside `out`,
    with its suffix); `out` is replaced only when the block succeeds. A
    failed write (a full disk: OSError ENOSPC) removes `tmp` and is one
    StickleError naming `out`, which is left as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.part{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as e:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(e, OSError):
            raise StickleError(
                f"{path}: cannot write it ({e.strerror or e}); nothing was replaced"
            ) from None
        raise
