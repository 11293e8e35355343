"""The OpenCL runtimes this Python environment holds, registered with the
ICD loader before pyopencl first asks it for platforms.

pyopencl's loader reads the vendor files of /etc/OpenCL/vendors and of its
own folder (PoCL's and Oclgrind's wheels put theirs there), but not the
environment's `<prefix>/etc/OpenCL/vendors`, where Intel's CPU runtime
(intel-opencl-rt) puts one naming the build machine's path. `register` reads
every vendor file there, finds the library it names in `<prefix>/lib` when
the named path is missing, loads it (and, when the loader path lacks them,
the neighbours it needs from its own folder, with RTLD_GLOBAL; the runtime
itself stays local, its cl* symbols shadowing no other's) and names it
in OCL_ICD_FILENAMES, which the loader adds to the runtimes it finds itself.
A runtime that cannot load keeps its one-line reason (`problems`).
"""

import ctypes
import functools
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

FILENAMES = "OCL_ICD_FILENAMES"
_MISSING = re.compile(r"^(\S+): cannot open shared object file")


@dataclass(frozen=True)
class Runtime:
    """One vendor file of the environment: the library it names, found
    (None: not installed, as the FPGA emulator's file intel-opencl-rt ships
    without its library), and why it cannot load (None: it loads)."""

    icd: Path
    library: Path | None
    problem: str | None = None


def vendor_folder(prefix: str | None = None) -> Path:
    """The vendor folder of the environment at `prefix` (default: this one)."""
    return Path(prefix or sys.prefix) / "etc" / "OpenCL" / "vendors"


def _located(icd: Path, prefix: str) -> Runtime:
    named = Path(icd.read_text(encoding="utf-8", errors="replace").strip())
    for path in (named, Path(prefix) / "lib" / named.name):
        if path.is_absolute() and path.is_file():
            return Runtime(icd, path)
    return Runtime(icd, None)


def _load(library: Path) -> str | None:
    """Load `library`, first loading each neighbour in its folder that the
    dynamic loader cannot find; None, or the one line why it cannot load."""
    loaded: set[Path] = set()
    while True:
        try:
            ctypes.CDLL(str(library))  # local: its cl* symbols shadow no other
            return None
        except OSError as e:
            message = str(e).removeprefix(f"{library}: ")
            missing = _MISSING.match(message)
            neighbour = library.parent / missing.group(1) if missing else None
            if neighbour is None or neighbour in loaded or not neighbour.is_file():
                return f"{library.name} cannot load: {message}"
            try:
                ctypes.CDLL(str(neighbour), mode=ctypes.RTLD_GLOBAL)
            except OSError as inner:
                return f"{library.name} cannot load: {inner}"
            loaded.add(neighbour)


def environment_runtimes(prefix: str) -> list[Runtime]:
    """Every vendor file in the environment's vendor folder, located and
    loaded (a runtime found but not loadable carries its reason)."""
    folder = vendor_folder(prefix)
    found = []
    for icd in sorted(folder.glob("*.icd")) if folder.is_dir() else []:
        runtime = _located(icd, prefix)
        if runtime.library is not None:
            problem = _load(runtime.library)
            runtime = Runtime(icd, runtime.library, problem)
        found.append(runtime)
    return found


def register(prefix: str | None = None) -> tuple[Runtime, ...]:
    """Add the loadable runtimes of the environment at `prefix` (default: this
    one) to OCL_ICD_FILENAMES, once per process and environment, before the
    loader's first platform query; a value the user set is kept, the
    runtimes appended."""
    return _registered(prefix or sys.prefix)


@functools.cache
def _registered(prefix: str) -> tuple[Runtime, ...]:
    runtimes = tuple(environment_runtimes(prefix))
    named = [p for p in os.environ.get(FILENAMES, "").split(":") if p]
    for r in runtimes:
        if r.library is not None and r.problem is None and str(r.library) not in named:
            named.append(str(r.library))
    if named:
        os.environ[FILENAMES] = ":".join(named)
    return runtimes


def problems(prefix: str | None = None) -> list[str]:
    """One line for each runtime of the environment that is installed (its
    library is there) but cannot load."""
    return [r.problem for r in register(prefix) if r.problem is not None]
