"""Lockstep: the runs of a shard advance together, one engine call a generation.

The shard's runs are grouped into flocks (runs of the paper's GA that breed
alike, `stickles.sweep.flock`; a run of another strategy is a flock of its
own, stepped by its strategy's ask/tell). Each generation every unfinished
flock's population
is evaluated in ONE engine call (one kernel launch on the OpenCL engine, its
layout reused from generation to generation, `stickles.sweep.packing`), and
each flock breeds its runs' next generations as whole arrays, every run with
its own generator: the children `stickles.evolve.Run`'s step breeds for a
lone `stickles evolve`, bit for bit. The engine scores every stickle
independently of the batch it is in, so a run's scores do not depend on its
shard either.

`run_shard(spec)` is a pure function of its spec (a cluster may run it again
elsewhere); it writes nothing and returns every run's generations.
"""

import dataclasses
import hashlib
import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..config import Setup
from ..engines import get_engine
from ..engines.base import TimedEngine
from ..provenance import collect
from ..strategies.budget import steady_population
from .flock import Flock, RunResult, SoloFlock, flock_key
from .packing import ShardEngine
from .spec import RunPlan

LAUNCH_STICKLES = 4096  # stickles a launch needs to fill a device (default shards)


@dataclass(frozen=True)
class ShardSpec:
    """The runs of a shard, all on one engine and precision (picklable).

    configs: each run's resolved configuration (`Setup.to_json`), in run_ids
    order. device: the OpenCL device ('P:D' or a name substring; None: the
    PYOPENCL_CTX variable, else the default device).
    """

    shard_id: str
    run_ids: tuple[str, ...]
    configs: tuple[str, ...]
    engine: str
    precision: str
    populations: bool = False  # keep every generation's whole population
    device: str | None = None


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
    """What a shard sends back: its runs, where it ran and how long it took."""

    shard_id: str
    runs: tuple[RunResult, ...]
    host: str  # the machine's name
    device: str  # the OpenCL device's name, or "numpy"
    worker: str  # the Dask worker's address, or "local"
    timings: Timings
    launches: int  # engine calls, one a generation
    provenance: dict  # what ran it (stickles.provenance.collect)


def _flocks(spec: ShardSpec) -> list[Flock]:
    """The shard's runs grouped into flocks, in order of their first run (the
    paper GA's runs by `flock_key`, any other strategy's run alone); equal
    bodies and worlds are one object (the layout packs each once)."""
    cache: dict = {}
    groups: dict[tuple, tuple[list[str], list[Setup]]] = {}
    for run_id, text in zip(spec.run_ids, spec.configs, strict=True):
        setup = Setup.from_json(text, f"shard {spec.shard_id}: run {run_id}", cache)
        key = flock_key(setup) if setup.experiment.strategy == "paper" else run_id
        ids, setups = groups.setdefault(key, ([], []))
        ids.append(run_id)
        setups.append(setup)
    return [
        Flock(ids, setups, spec.populations)
        if setups[0].experiment.strategy == "paper"
        else SoloFlock(ids[0], setups[0], spec.populations)
        for ids, setups in groups.values()
    ]


def run_shard(
    spec: ShardSpec, on_generation: Callable[[int, int], None] | None = None
) -> ShardResult:
    """Run a shard's runs in lockstep to their last generation.

    on_generation(finished, total), if given, is called after each generation
    (total: the most generations of any run).
    """
    t0 = time.perf_counter()
    engine = get_engine(spec.engine, spec.precision, device=spec.device)
    shard_engine = ShardEngine(engine)
    flocks = _flocks(spec)
    total = max(f.generations for f in flocks)
    kernel = build = transfer = ga = 0.0
    launches = 0
    while active := [f for f in flocks if not f.done]:
        t1 = time.perf_counter()
        fitness = shard_engine.evaluate(active)
        seconds = time.perf_counter() - t1
        in_kernel, built = seconds, 0.0
        if isinstance(engine, TimedEngine):
            in_kernel, built = engine.last_kernel_seconds, engine.last_build_seconds
        kernel, build = kernel + in_kernel, build + built
        transfer += seconds - in_kernel - built
        launches += 1
        stickles = sum(f.size for f in active)
        for f, fit in zip(active, fitness, strict=True):
            share = seconds * f.population.shape[1] / stickles
            ga += f.tell(fit, [share] * len(f.run_ids))
        if on_generation is not None:
            on_generation(launches, total)
    by_id = {r.run_id: r for f in flocks for r in f.results()}
    results = tuple(by_id[r] for r in spec.run_ids)
    genes = shard_engine.genes_seconds
    timings = Timings(time.perf_counter() - t0, kernel, build, transfer, ga, genes)
    device = getattr(engine, "device_name", spec.engine)
    return ShardResult(
        spec.shard_id,
        results,
        socket.gethostname(),
        device,
        "local",
        timings,
        launches,
        collect(engine),
    )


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
) -> list[ShardSpec]:
    """Shards of at most `shard_runs` runs (None: `fill_runs`), each of one
    engine and precision, in plan order."""
    groups: dict[tuple[str, str], list[RunPlan]] = {}
    for p in plans:
        exp = p.setup.experiment
        groups.setdefault((exp.engine, exp.precision), []).append(p)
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
                )
            )
    return shards
