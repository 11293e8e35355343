"""Lockstep: the runs of a shard advance together, one engine call a generation.

The shard's runs are grouped into flocks (runs of the paper's GA that breed
alike, `stickles.sweep.flock`; a run of another strategy is a flock of its
own, stepped as a lone run is). Each generation every unfinished
flock's population
is evaluated in ONE engine call (one kernel launch on the OpenCL engine, its
layout reused from generation to generation, `stickles.sweep.packing`), and
each flock breeds its runs' next generations as whole arrays, every run with
its own generator: the children `stickles.evolve.Run`'s step breeds for a
lone `stickles evolve`, bit for bit. The engine scores every stickle
independently of the batch it is in, so a run's scores do not depend on its
shard either.

A shard's runs start at generation 0 or at the checkpoints its spec carries
(a resumed sweep's, or the previous slice's on a cluster), and it may stop
after `seconds` (a slice: every run's checkpoint comes back with its
generations, and the next slice continues from there). `run_shard(spec)`
writes nothing; every generation it returns is a pure function of the spec
(a cluster may run it again elsewhere), and a `progress` callback receives
the generations told so far every `every` seconds, each run's with its
checkpoint, so that its caller can write them as they come.
"""

import dataclasses
import hashlib
import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..config import Setup
from ..engines import default_precision, get_engine
from ..engines.base import TimedEngine
from ..results.provenance import collect
from ..results.records import Checkpoint
from ..strategies.budget import steady_population
from ..strategies.registry import STRATEGIES
from .flock import Flock, RunResult, flock_key
from .packing import ShardEngine
from .spec import RunPlan

LAUNCH_STICKLES = 4096  # stickles a launch needs to fill a device (default shards)
WRITE_SHARE = 0.02  # `progress` waits until its last call is this share of the time


@dataclass(frozen=True)
class ShardSpec:
    """The runs of a shard, all on one engine and precision (picklable).

    configs: each run's resolved configuration (`Setup.to_json`), in run_ids
    order. device: the OpenCL device ('P:D' or a name substring; None: the
    PYOPENCL_CTX variable, else the default device). checkpoints: where each
    run starts (None: generation 0; empty: all at generation 0). seconds:
    stop at the first generation that ends this long after the start (a
    slice; None: run to the end).
    """

    shard_id: str
    run_ids: tuple[str, ...]
    configs: tuple[str, ...]
    engine: str
    precision: str
    populations: bool = False  # keep every generation's whole population
    device: str | None = None
    checkpoints: tuple[Checkpoint | None, ...] = ()
    seconds: float | None = None

    def starts(self) -> tuple[Checkpoint | None, ...]:
        """Each run's checkpoint, None where it starts at generation 0."""
        return self.checkpoints or (None,) * len(self.run_ids)

    def then(self, result: "ShardResult") -> "ShardSpec | None":
        """The slice after `result` (this spec's): its unfinished runs from
        their checkpoints; None when every run is done."""
        left = [r for r in result.runs if not r.done]
        if not left:
            return None
        configs = dict(zip(self.run_ids, self.configs, strict=True))
        return dataclasses.replace(
            self,
            run_ids=tuple(r.run_id for r in left),
            configs=tuple(configs[r.run_id] for r in left),
            checkpoints=tuple(r.checkpoint for r in left),
        )


@dataclass(frozen=True)
class Timings:
    """Seconds of a shard's wall time by kind of work."""

    wall: float = 0.0  # the whole shard, the engine's start included
    kernel: float = 0.0  # the kernel (OpenCL profiling), or numpy's evaluation
    build: float = 0.0  # building kernel programs not built before
    transfer: float = 0.0  # the rest of the engine calls: packing, copies, and
    # the driver's compile of a new program at its first launch (PoCL's)
    ga: float = 0.0  # breeding: selection, crossover, mutation, statistics
    genes: float = 0.0  # of transfer: gene coefficients and launch layouts

    def __add__(self, other: "Timings") -> "Timings":
        return Timings(
            *(
                a + b
                for a, b in zip(
                    dataclasses.astuple(self), dataclasses.astuple(other), strict=True
                )
            )
        )


@dataclass(frozen=True)
class ShardResult:
    """What a shard (or a slice of it) sends back: its runs' generations not
    yet handed to `progress`, where it ran and how long it took."""

    shard_id: str
    runs: tuple[RunResult, ...]
    host: str  # the machine's name
    device: str  # the OpenCL device's name, or "numpy"
    worker: str  # the Dask worker's address, or "local"
    timings: Timings
    launches: int  # engine calls, one a generation
    provenance: dict  # what ran it (stickles.results.provenance.collect)


def _flocks(spec: ShardSpec) -> list[Flock]:
    """The shard's runs grouped into flocks, in order of their first run (the
    runs of a strategy that steps as a flock by `flock_key` and starting
    generation, any other strategy's run alone); equal bodies and worlds are
    one object (the layout packs each once)."""
    cache: dict = {}
    groups: dict[tuple | str, tuple[list[str], list[Setup], list]] = {}
    for run_id, text, cp in zip(spec.run_ids, spec.configs, spec.starts(), strict=True):
        setup = Setup.from_json(text, f"shard {spec.shard_id}: run {run_id}", cache)
        start = 0 if cp is None else cp.next_gen
        flock = STRATEGIES[setup.experiment.strategy].flock
        key = (flock_key(setup), start) if flock else run_id
        ids, setups, cps = groups.setdefault(key, ([], [], []))
        ids.append(run_id)
        setups.append(setup)
        cps.append(cp)
    return [
        Flock(ids, setups, spec.populations, None if cps[0] is None else cps)
        for ids, setups, cps in groups.values()
    ]


class _Tally:
    """A shard's time and launches since the last result handed over."""

    def __init__(self, spec: ShardSpec, engine, shard_engine: ShardEngine, t0: float):
        self.spec, self.engine, self.shard_engine = spec, engine, shard_engine
        self.device = getattr(engine, "device_name", spec.engine)
        self.host = socket.gethostname()
        self.start = t0  # the engine's start counts in the first result
        self._reset(t0)

    def _reset(self, now: float) -> None:
        self.mark, self.genes = now, self.shard_engine.genes_seconds
        self.kernel = self.build = self.transfer = self.ga = 0.0
        self.launches = 0

    def launch(self, seconds: float, ga: float) -> None:
        """One engine call of `seconds`, then `ga` seconds of breeding."""
        in_kernel, built = seconds, 0.0
        if isinstance(self.engine, TimedEngine):
            in_kernel = self.engine.last_kernel_seconds
            built = self.engine.last_build_seconds
        self.kernel, self.build = self.kernel + in_kernel, self.build + built
        self.transfer += seconds - in_kernel - built
        self.ga += ga
        self.launches += 1

    def result(self, flocks: list[Flock]) -> ShardResult:
        """Every run's generations since the last result (in the spec's
        order), with the time and launches they took."""
        by_id = {r.run_id: r for f in flocks for r in f.drain()}
        now = time.perf_counter()
        genes = self.shard_engine.genes_seconds - self.genes
        wall = now - self.mark
        timings = Timings(wall, self.kernel, self.build, self.transfer, self.ga, genes)
        runs = tuple(by_id[r] for r in self.spec.run_ids)
        out = ShardResult(
            self.spec.shard_id,
            runs,
            self.host,
            self.device,
            "local",
            timings,
            self.launches,
            collect(self.engine),
        )
        self._reset(now)
        return out


def run_shard(
    spec: ShardSpec,
    progress: Callable[[ShardResult], None] | None = None,
    every: float = 0.0,
) -> ShardResult:
    """Run a shard's runs in lockstep to their last generation (or to the end
    of the slice `spec.seconds`).

    progress(result), if
    given, receives every run's generations told so far (`Flock.drain`, each
    run's with its checkpoint) at the first generation that ends `every`
    seconds after the last call, or later, so that the calls take at most
    WRITE_SHARE of the time (the wait after a call of d seconds is at least
    d / WRITE_SHARE); the returned result holds the rest. Each
    result's timings and launches are its own (they add up to the shard's).
    """
    t0 = time.perf_counter()
    engine = get_engine(spec.engine, spec.precision, device=spec.device)
    shard_engine = ShardEngine(engine)
    tally = _Tally(spec, engine, shard_engine, t0)
    flocks = _flocks(spec)
    launches, wait = 0, every
    while active := [f for f in flocks if not f.done]:
        elapsed = time.perf_counter() - tally.start
        if spec.seconds is not None and launches and elapsed >= spec.seconds:
            break
        t1 = time.perf_counter()
        scores = shard_engine.evaluate_all(active)
        seconds = time.perf_counter() - t1
        stickles = sum(f.size for f in active)
        ga = 0.0
        for f, (fit, shares) in zip(active, scores, strict=True):
            share = seconds * f.population.shape[1] / stickles
            ga += f.tell(fit, [share] * len(f.run_ids), shares)
        tally.launch(seconds, ga)
        launches += 1
        if progress is not None and time.perf_counter() - tally.mark >= wait:
            t2 = time.perf_counter()
            progress(tally.result(flocks))
            wait = max(every, (time.perf_counter() - t2) / WRITE_SHARE)
    return tally.result(flocks)


def fill_runs(plan: RunPlan) -> int:
    """Runs of this kind that fill a launch: LAUNCH_STICKLES stickles after
    generation 0 (128 of the paper's runs of 32 children, or of any
    strategy's runs of 32 a generation)."""
    per_run = steady_population(plan.setup.experiment)
    return max(1, math.ceil(LAUNCH_STICKLES / per_run))


def make_shards(
    plans: list[RunPlan],
    shard_runs: int | None = None,
    populations: bool = False,
    device: str | None = None,
    checkpoints: dict[str, Checkpoint] | None = None,
    seconds: float | None = None,
) -> list[ShardSpec]:
    """Shards of at most `shard_runs` runs (None: `fill_runs`), each of one
    engine and precision, in plan order; a run in `checkpoints` starts at
    its checkpoint; seconds: each shard's first slice (None: all of it)."""
    checkpoints = checkpoints or {}
    groups: dict[tuple[str, str], list[RunPlan]] = {}
    for p in plans:
        exp = p.setup.experiment  # its precision filled in (spec.expand)
        precision = exp.precision or default_precision(exp.engine)
        groups.setdefault((exp.engine, precision), []).append(p)
    shards = []
    for (engine, precision), group in groups.items():
        size = shard_runs or fill_runs(group[0])
        for i in range(0, len(group), size):
            part = group[i : i + size]
            ids = tuple(p.run_id for p in part)
            digest = hashlib.sha256("\n".join(ids).encode()).hexdigest()[:12]
            shards.append(
                ShardSpec(
                    digest,
                    ids,
                    tuple(p.setup.to_json() for p in part),
                    engine,
                    precision,
                    populations,
                    device,
                    tuple(checkpoints.get(i) for i in ids),
                    seconds,
                )
            )
    return shards
