"""Resource bounds: estimate what a piece of work needs, refuse it before it
starts when that exceeds a documented cap or the machine's available memory.

Caps (each overridable by an environment variable):

    MAX_FRAMES = 100_000    frames per evaluation (27 min at 60 fps; the paper
                            runs 900)                    STICKLES_MAX_FRAMES
    MAX_RUNS = 100_000      runs per sweep (grid cells x seeds; the paper's
                            grid is 256)                 STICKLES_MAX_RUNS
    memory                  the estimate must fit the available memory
                            (MemAvailable)               STICKLES_MAX_MEMORY
                            (bytes, or with K, M, G, T: "2G")

The estimates count the large arrays (genomes, sine tables, states, recorded
trajectories, rendered images) at 8 bytes a number and double them for the
temporaries; they are upper bounds meant to catch the absurd, not to bill
bytes. The refusal is one line with the estimate and the limit.
"""

import os
from dataclasses import dataclass

from .errors import StickleError
from .ranges import ENV_COUNT, MAX_INT
from .results.store import open_store
from .strategies.budget import first_population, steady_population

MAX_FRAMES = 100_000
MAX_RUNS = 100_000
_SLACK = 2  # temporaries: every large array counted twice
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def _env_int(name: str, default: int) -> int:
    text = os.environ.get(name, "").strip().upper().removesuffix("B")
    if not text:
        return default
    unit = text[-1] if text[-1] in _UNITS else ""
    try:
        value = float(text[: len(text) - len(unit)]) * _UNITS[unit]
    except ValueError:
        raise StickleError(
            f"environment variable {name}: a number (optionally with K, M, G "
            f"or T) is expected, got {os.environ[name]!r}"
        ) from None
    problem = ENV_COUNT.problem(value)
    if problem is not None:
        raise StickleError(f"environment variable {name}: {problem}")
    return int(value)


def max_frames() -> int:
    return _env_int("STICKLES_MAX_FRAMES", MAX_FRAMES)


def max_runs() -> int:
    return _env_int("STICKLES_MAX_RUNS", MAX_RUNS)


def available_memory() -> int:
    """Bytes of memory available to a new allocation: STICKLES_MAX_MEMORY, else
    the kernel's MemAvailable, else the free physical pages."""
    limit = _env_int("STICKLES_MAX_MEMORY", 0)
    if limit:
        return limit
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return MAX_INT


def size(n: float) -> str:
    """Bytes as '12.3 GiB' (or MiB, KiB)."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n / 2**10:.1f} KiB"


@dataclass(frozen=True)
class Work:
    """An evaluation's shape: stickles of one body in one world."""

    stickles: int
    frames: int
    ns: int
    n_dof: int
    n_vertices: int
    recorded: int = 0  # stickles whose trajectories are kept

    def bytes(self) -> int:
        per_stickle = self.n_dof * self.ns * 2 * 3 + self.n_vertices * 3 * 12
        tables = (self.frames + 1) * self.ns * 2
        record = self.recorded * (self.frames + 1) * self.n_vertices * 5
        return _SLACK * 8 * (self.stickles * per_stickle + tables + record)


def check_frames(frames: int, what: str) -> None:
    """`frames` frames per evaluation within the cap."""
    cap = max_frames()
    if frames > cap:
        raise StickleError(
            f"{what}: {frames} frames an evaluation exceed the cap of {cap} "
            "(set STICKLES_MAX_FRAMES to raise it)"
        )


def check_memory(need: int, what: str) -> None:
    """`need` bytes within the available memory."""
    limit = available_memory()
    if need > limit:
        raise StickleError(
            f"{what}: needs about {size(need)} of memory, more than the "
            f"{size(limit)} available (STICKLES_MAX_MEMORY overrides the limit)"
        )


def check_work(work: Work, what: str, extra: int = 0) -> None:
    """An evaluation (plus `extra` bytes, e.g. rendered images) within the
    frames cap and the available memory."""
    check_frames(work.frames, what)
    check_memory(work.bytes() + extra, what)


def setup_work(setup) -> Work:
    """The largest evaluation a run of `setup` (a stickles.config.Setup)
    makes: its largest generation, none recorded."""
    exp = setup.experiment
    body = setup.body
    return Work(
        max(first_population(exp), steady_population(exp)),
        setup.world.frames,
        setup.experiment.controller.ns,
        body.n_dof,
        body.n_vertices,
    )


def check_setup(setup, what: str) -> None:
    """A run of `setup` within the frames cap and the available memory."""
    check_work(setup_work(setup), what)


ROW_BYTES = 1024  # a stored generation read: its numbers as Python objects


def check_results(paths, what: str) -> None:
    """Reading every generation of the results files `paths` (run folders or
    .db files) within the available memory: their rows and best genomes."""
    need = 0
    for path in paths:
        with open_store(path) as store:
            need += store.read_bytes(ROW_BYTES)
    check_memory(_SLACK * need, what)


def check_runs(n_runs: int, what: str) -> None:
    """A sweep of `n_runs` runs within the cap (checked before any cell is
    built)."""
    cap = max_runs()
    if n_runs > cap:
        raise StickleError(
            f"{what}: {n_runs} runs (grid cells x seeds) exceed the cap of {cap} "
            "runs a sweep (set STICKLES_MAX_RUNS to raise it)"
        )
