"""Lockstep: the runs of a shard advance together, one engine call a generation.

Each generation every unfinished run of the shard is asked for its
population, all of them are evaluated in ONE `evaluate_many` call (one kernel
launch on the OpenCL engine), and each run is told its own scores and breeds
with its own generator. That is `stickles.evolve.Run`'s step, the one a lone
`stickles evolve` takes, and the engine scores every stickle independently of
the batch it is in, so a run's scores do not depend on its shard, bit for bit.

`run_shard(spec)` is a pure function of its spec (a cluster may run it again
elsewhere); it writes nothing and returns every run's generations.
"""

import dataclasses
import hashlib
import json
import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import Setup
from ..engines import Evaluation, Job, get_engine
from ..evolve import Run
from ..store import Checkpoint, GenerationStats
from ..strategies.budget import steady_population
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
class RunResult:
    """A finished run: its generations (G of them), the best genome of each,
    (G, n_dof, ns, 2), and, if the shard kept them, every generation's
    (genomes (n, n_dof, ns, 2), fitness (n,))."""

    run_id: str
    generations: tuple[GenerationStats, ...]
    best_genomes: np.ndarray
    populations: tuple[tuple[np.ndarray, np.ndarray], ...] | None


@dataclass(frozen=True)
class Timings:
    """Seconds of a shard's wall time by kind of work."""

    wall: float = 0.0  # the whole shard, the engine's start included
    kernel: float = 0.0  # the kernel (OpenCL profiling), or numpy's evaluation
    build: float = 0.0  # building kernel programs not built before
    transfer: float = 0.0  # the rest of the engine calls: packing, copies, and
    # the driver's compile of a new program at its first launch (PoCL's)
    ga: float = 0.0  # ask and tell: selection, crossover, mutation, statistics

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


class _Collector:
    """The store that a shard's `Run`s write to: memory (a shard writes no file)."""

    def __init__(self, populations: bool):
        self.populations = populations
        self.stats: dict[str, list[GenerationStats]] = {}
        self.best: dict[str, list[np.ndarray]] = {}
        self.pops: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}

    def create_run(self, run_id: str, *_) -> None:
        self.stats[run_id], self.best[run_id], self.pops[run_id] = [], [], []

    def commit_generation(
        self,
        run_id: str,
        stats: GenerationStats,
        genomes: np.ndarray,
        fitness: np.ndarray,
        checkpoint: Checkpoint,
        population: bool = True,
    ) -> None:
        self.stats[run_id].append(stats)
        self.best[run_id].append(genomes[stats.best_index].copy())
        if self.populations:
            self.pops[run_id].append((genomes, np.asarray(fitness, np.float64)))

    def result(self, run_id: str) -> RunResult:
        pops = tuple(self.pops[run_id]) if self.populations else None
        return RunResult(
            run_id, tuple(self.stats[run_id]), np.stack(self.best[run_id]), pops
        )


def _evaluate(engine, jobs: list[Job]) -> list[Evaluation]:
    """One launch for every job where the engine takes a list (OpenCL); the
    numpy engine evaluates them in turn."""
    many = getattr(engine, "evaluate_many", None)
    return many(jobs) if many is not None else [engine.evaluate(j) for j in jobs]


def run_shard(
    spec: ShardSpec, on_generation: Callable[[int, int], None] | None = None
) -> ShardResult:
    """Run a shard's runs in lockstep to their last generation.

    on_generation(finished, total), if given, is called after each generation
    (total: the most generations of any run).
    """
    t0 = time.perf_counter()
    engine = get_engine(spec.engine, spec.precision, device=spec.device)
    collector = _Collector(spec.populations)
    bodies: dict[str, object] = {}  # one Body object per body: packed once a launch
    runs = []
    for run_id, text in zip(spec.run_ids, spec.configs, strict=True):
        setup = Setup.from_json(text, f"shard {spec.shard_id}: run {run_id}")
        key = json.dumps(setup.body_table, sort_keys=True)
        setup = dataclasses.replace(setup, body=bodies.setdefault(key, setup.body))
        runs.append(Run.create(collector, setup, run_id, run_id=run_id))
    total = max(r.setup.experiment.total_generations for r in runs)
    kernel = build = transfer = 0.0
    launches = 0
    while active := [r for r in runs if not r.done]:
        jobs = [Job(r.ask(), r.setup.body, r.setup.world) for r in active]
        if hasattr(engine, "last_build_seconds"):
            engine.last_build_seconds = 0.0  # set again only by a new build
        t1 = time.perf_counter()
        evaluations = _evaluate(engine, jobs)
        seconds = time.perf_counter() - t1
        in_kernel = getattr(engine, "last_kernel_seconds", seconds)
        built = getattr(engine, "last_build_seconds", 0.0)
        kernel, build = kernel + in_kernel, build + built
        transfer += seconds - in_kernel - built
        launches += 1
        stickles = sum(j.batch for j in jobs)
        for run, job, ev in zip(active, jobs, evaluations, strict=True):
            run.tell(ev.fitness, seconds * job.batch / stickles)
        if on_generation is not None:
            on_generation(launches, total)
    results = tuple(collector.result(r) for r in spec.run_ids)
    ga = sum(g.host_seconds for r in results for g in r.generations)
    timings = Timings(time.perf_counter() - t0, kernel, build, transfer, ga)
    device = getattr(engine, "device_name", spec.engine)
    return ShardResult(
        spec.shard_id, results, socket.gethostname(), device, "local", timings, launches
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
