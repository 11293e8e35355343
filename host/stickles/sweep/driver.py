"""A sweep from start to finish: skip what the results file has done, run the
rest in shards (here, one after another, or on a Dask cluster), and write
every run's progress as it comes: here at most every `flush_seconds`, on a
cluster every slice of `slice_seconds` of a shard, each write one
transaction holding every generation since the last and the checkpoint that
continues each run. Ctrl-C, a failure or a kill leaves the runs at their
last written generation ('interrupted'; `sweep status` tells a dead writer's
'running' ones from live ones); running the sweep again continues each from
there, to the same results as a sweep never stopped.

Work lost to a kill: here, at most the generations of the one running shard
told since its last write (`flush_seconds` apart, or more where the writes
would take over lockstep.WRITE_SHARE of the time; plus the generation then
running); on a cluster, a lost worker costs its slice (at most `slice_seconds`
plus one generation of one shard, which the scheduler runs again elsewhere), a
lost client every slice in flight (as much, for each busy worker).
"""

import contextlib
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import Progress

from .. import terminal
from ..errors import StickleError
from ..limits import check_memory, setup_work
from ..outputs import check_store, make_parents
from ..ranges import check_option
from ..results.lock import WriterLock
from ..results.records import GenerationStats, OnGeneration
from ..results.store import Store
from ..results.sweeps import done_ids
from .address import check_address
from .lockstep import ShardResult, ShardSpec, Timings, fill_runs, make_shards, run_shard
from .outside import entry_point, is_outside, run_outside
from .spec import RunPlan, Sweep
from .store import (
    mark_interrupted,
    mark_running,
    register,
    resume_points,
    write_slice,
)

FLUSH_SECONDS = 1.0  # a local sweep writes its progress at most this often
SLICE_SECONDS = 10.0  # a cluster's task: this much of a shard, then it returns

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepOutcome:
    """What one `run_sweep` call did."""

    total: int  # runs in the sweep
    skipped: int  # done before this call
    written: int  # finished and written by this call
    shards: int  # shards finished by this call
    timings: Timings  # summed over those shards (their wall times too)
    store_seconds: float  # writing the results file (within the shards' wall
    # time for a local sweep, which writes between generations)
    wall_seconds: float  # this call, start to end
    resumed: int = 0  # runs continued from a checkpoint


class _Writer:
    """Writes each result that comes back and keeps the tally of the call."""

    def __init__(
        self,
        store: Store,
        sweep: Sweep,
        plans: dict[str, RunPlan],
        progress: Progress,
        on_generation: OnGeneration | None,
        finished: set[str],
    ):
        self.store, self.sweep, self.plans = store, sweep, plans
        self.progress, self.on_generation = progress, on_generation
        self.timings, self.store_seconds = Timings(), 0.0
        self.finished = finished  # the runs this call finished
        self.walls: dict[str, float] = {}
        self.sessions: dict[str, str] = {}  # run id -> provenance recorded
        self.shards: dict[str, list] = {}  # id -> [runs left, launches, wall]
        self.shards_done = 0
        total = sum(p.setup.experiment.total_generations for p in plans.values())
        self.gens = progress.add_task("generations", total=total)
        self.runs_bar = progress.add_task("runs", total=len(plans))

    def started(self, shard: ShardSpec, starts: dict) -> None:
        self.shards[shard.shard_id] = [len(shard.run_ids), 0, 0.0]
        done = sum(starts[r].next_gen for r in shard.run_ids if r in starts)
        self.progress.advance(self.gens, done)

    def take(self, result: ShardResult) -> None:
        t1 = time.perf_counter()
        share = result.timings.wall / max(1, len(result.runs))
        for run in result.runs:
            self.walls[run.run_id] = self.walls.get(run.run_id, 0.0) + share
        ids = write_slice(
            self.store,
            self.sweep.sweep_id,
            self.plans,
            result,
            self.walls,
            self.sessions,
        )
        self.store_seconds += time.perf_counter() - t1
        self.timings += result.timings
        self.finished.update(ids)
        self.progress.advance(self.gens, sum(len(r.generations) for r in result.runs))
        self.progress.advance(self.runs_bar, len(ids))
        tally = self.shards[result.shard_id]
        tally[0] -= len(ids)
        tally[1] += result.launches
        tally[2] += result.timings.wall
        if self.on_generation is not None:
            for run in result.runs:
                for g in run.generations:
                    self.on_generation(run.run_id, g.gen, g)
        if ids and tally[0] == 0:
            self.shards_done += 1
            log.info("shard %s done (%d so far)", result.shard_id, self.shards_done)
            self.progress.console.print(
                f"shard {result.shard_id}: {tally[1]} launches on "
                f"{result.device} ({result.worker}, {result.host}) in "
                f"{tally[2]:.1f} s",
                soft_wrap=True,
            )

    def outside(self, plan: RunPlan, device: str | None) -> None:
        """Run an outside optimiser's run, its generations counted as they
        are written."""

        def told(run_id: str, gen: int, stats: GenerationStats) -> None:
            self.progress.advance(self.gens, 1)
            if self.on_generation is not None:
                self.on_generation(run_id, gen, stats)

        keep = self.sweep.spec.populations
        wall = run_outside(self.store, self.sweep.sweep_id, plan, device, told, keep)
        self.finished.add(plan.run_id)
        self.progress.advance(self.runs_bar, 1)
        optimiser = plan.setup.experiment.external.optimiser
        self.progress.console.print(
            f"run {plan.name}: {optimiser} in {wall:.1f} s", soft_wrap=True
        )


def _check_shards(sweep: Sweep, shard_runs: int | None) -> None:
    """Each shard's launch (all its runs' largest generations at once) within
    the available memory, and each outside run's entry point found, before
    anything is written."""
    plans = {p.run_id: p for p in sweep.runs}
    for plan in sweep.runs:
        if is_outside(plan):
            entry_point(plan)
    ours = [p for p in sweep.runs if not is_outside(p)]
    for shard in make_shards(ours, shard_runs):
        need = sum(setup_work(plans[r].setup).bytes() for r in shard.run_ids)
        runs = len(shard.run_ids)
        check_memory(need, f"shard {shard.shard_id} ({runs} runs a launch)")


def check_options(
    sweep: Sweep,
    db: str | Path,
    shard_runs: int | None = None,
    scheduler: str | None = None,
    device: str | None = None,
) -> Path:
    """What `run_sweep` refuses before anything is made, the same for a dry
    run: --shard-runs out of range, --device with --scheduler, a malformed
    scheduler address, a --db name it would not write, a shard beyond the
    available memory; returns the results file's path."""
    check_option("--shard-runs", shard_runs)
    if scheduler is not None and device is not None:
        raise StickleError(
            "--device is for a local sweep: give each worker its "
            "device with `stickles worker --device`"
        )
    if scheduler is not None:
        check_address(scheduler)
    path = check_store(db, "--db")
    _check_shards(sweep, shard_runs)
    return path


def _cluster(scheduler: str | None):
    """The Dask cluster at `scheduler` (None: none), connected or one
    StickleError."""
    if scheduler is None:
        return None
    from .dask import DaskCluster

    return DaskCluster(scheduler)


def _closing(cluster) -> contextlib.AbstractContextManager:
    """Closes `cluster` (None: nothing) on leaving."""
    return contextlib.nullcontext() if cluster is None else contextlib.closing(cluster)


def run_sweep(
    sweep: Sweep,
    db: str | Path,
    shard_runs: int | None = None,
    scheduler: str | None = None,
    device: str | None = None,
    console: Console | None = None,
    on_generation: OnGeneration | None = None,
    flush_seconds: float = FLUSH_SECONDS,
    slice_seconds: float = SLICE_SECONDS,
) -> SweepOutcome:
    """Run the sweep's unfinished runs into the results file `db`, each
    interrupted one from its last written generation (an outside
    optimiser's, stickles.sweep.outside, here after the shards, from
    generation 0).

    One process writes a results file at a time: a second is refused at once,
    naming the first.

    Args:
        sweep: What `stickles.sweep.spec.load_sweep` returns.
        db: The results file (created if missing; run again to finish it).
        shard_runs: Runs a shard (None: enough for one full launch, and on a
            cluster no more than spreads the runs over every worker).
        scheduler: A Dask scheduler's address (None: run here).
        device: The OpenCL device of a local sweep (a cluster's workers each
            use their own).
        console: Where the progress goes (None: nowhere).
        on_generation: Called as on_generation(run_id, generation, stats) for
            each generation of each run once it is written (a logger's hook).
        flush_seconds: A local sweep's longest wait between writes.
        slice_seconds: A cluster task's share of a shard (with flush_seconds,
            the bound on the work a kill loses).

    Returns:
        What was run, skipped and written, and the time it took.
    """
    db = check_options(sweep, db, shard_runs, scheduler, device)
    console = console or Console()
    t0 = time.perf_counter()
    make_parents(db, "--db")
    spec = sweep.spec
    cluster = _cluster(scheduler)  # first: one it cannot reach leaves no file
    with _closing(cluster), WriterLock(db), Store(db) as store:
        store.sync_less()
        register(store, sweep)
        done = done_ids(store, sweep.sweep_id)
        todo = [p for p in sweep.runs if p.run_id not in done]
        skipped = len(sweep.runs) - len(todo)
        starts = resume_points(store, [p.run_id for p in todo])
        resumed = f", {len(starts)} of them resumed" if starts else ""
        console.print(
            f"sweep {spec.name} ({sweep.sweep_id}): {len(sweep.runs)} "
            f"runs, {skipped} done, {len(todo)} to run{resumed} into {db}",
            soft_wrap=True,
        )
        if not todo:
            return SweepOutcome(
                len(sweep.runs), skipped, 0, 0, Timings(), 0.0, time.perf_counter() - t0
            )
        plans = {p.run_id: p for p in todo}
        outside = [p for p in todo if is_outside(p)]
        ours = [p for p in todo if not is_outside(p)]
        started: set[str] = set()
        finished: set[str] = set()
        try:
            with terminal.progress(console, remaining=True) as progress:
                writer = _Writer(store, sweep, plans, progress, on_generation, finished)

                def starting(shard: ShardSpec) -> None:
                    runs = [plans[r] for r in shard.run_ids]
                    mark_running(store, sweep.sweep_id, runs, starts)
                    started.update(shard.run_ids)
                    writer.started(shard, starts)

                if ours and scheduler is None:
                    shards = make_shards(
                        ours, shard_runs, spec.populations, device, starts
                    )
                    for shard in shards:
                        starting(shard)
                        writer.take(run_shard(shard, writer.take, flush_seconds))
                elif ours and cluster is not None:
                    size = shard_runs
                    if size is None:
                        spread = math.ceil(len(ours) / max(1, cluster.workers()))
                        size = min(fill_runs(ours[0]), spread)
                    shards = make_shards(
                        ours, size, spec.populations, None, starts, slice_seconds
                    )
                    for result in cluster.results(shards, starting):
                        writer.take(result)
                for plan in outside:
                    started.add(plan.run_id)
                    writer.outside(plan, device)
        except BaseException:
            # the first failure is the one to report: on a full disk this
            # may fail too (the runs then stay 'running': either continues)
            with contextlib.suppress(StickleError, OSError):
                mark_interrupted(store, sorted(started - finished))
            raise
    return SweepOutcome(
        len(sweep.runs),
        skipped,
        len(finished),
        writer.shards_done,
        writer.timings,
        writer.store_seconds,
        time.perf_counter() - t0,
        len(starts),
    )
