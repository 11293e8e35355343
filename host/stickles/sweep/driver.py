"""A sweep from start to finish: skip what the results file has done, run the
rest in shards (here, one after another, or on a Dask cluster), and write
each run as its shard comes back. Ctrl-C or a failure leaves the finished runs
written and the started ones 'interrupted'; running the sweep again finishes
the rest, to the same results."""

import contextlib
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console
from rich.progress import Progress

from .. import terminal
from ..errors import StickleError
from ..limits import check_memory, setup_work
from ..outputs import check_store, make_parents
from ..store import Store
from ..writelock import WriterLock
from .lockstep import ShardResult, ShardSpec, Timings, fill_runs, make_shards, run_shard
from .spec import Sweep
from .store import done_ids, mark_interrupted, mark_running, register, write_runs


@dataclass(frozen=True)
class SweepOutcome:
    """What one `run_sweep` call did."""

    total: int  # runs in the sweep
    skipped: int  # done before this call
    written: int  # finished and written by this call
    shards: int  # shards run by this call
    timings: Timings  # summed over those shards (their wall times too)
    store_seconds: float  # writing the results file
    wall_seconds: float  # this call, start to end


def _local(
    shards: list[ShardSpec], starting: Callable[[ShardSpec], None], progress: Progress
) -> Iterator[ShardResult]:
    """The shards one after another in this process, a bar for generations."""
    bar = progress.add_task("generations", total=None, visible=False)

    def on_generation(finished: int, total: int) -> None:
        progress.update(bar, completed=finished, total=total, visible=True)

    for shard in shards:
        starting(shard)
        progress.update(bar, completed=0, total=None, visible=False)
        yield run_shard(shard, on_generation)


def _check_shards(sweep: Sweep, shard_runs: int | None) -> None:
    """Each shard's launch (all its runs' largest generations at once) within
    the available memory, before anything is written."""
    plans = {p.run_id: p for p in sweep.runs}
    for shard in make_shards(list(sweep.runs), shard_runs):
        need = sum(setup_work(plans[r].setup).bytes() for r in shard.run_ids)
        runs = len(shard.run_ids)
        check_memory(need, f"shard {shard.shard_id} ({runs} runs a launch)")


def run_sweep(
    sweep: Sweep,
    db: str | Path,
    shard_runs: int | None = None,
    scheduler: str | None = None,
    device: str | None = None,
    console: Console | None = None,
) -> SweepOutcome:
    """Run the sweep's unfinished runs into the results file `db`.

    shard_runs: runs a shard (None: enough for one full launch, and on a
    cluster no more than spreads the runs over every worker). scheduler: a
    Dask scheduler's address (None: run here). device: the OpenCL device of
    a local sweep (a cluster's workers each use their own). One process
    writes a results file at a time: a second is refused at once, naming the
    first (stickles.writelock).
    """
    if shard_runs is not None and shard_runs < 1:
        raise StickleError(f"--shard-runs must be at least 1, got {shard_runs}")
    if scheduler is not None and device is not None:
        raise StickleError(
            "--device is for a local sweep: give each worker its "
            "device with `stickles worker --device`"
        )
    console = console or Console()
    t0 = time.perf_counter()
    db = check_store(db, "--db")
    _check_shards(sweep, shard_runs)
    make_parents(db, "--db")
    spec = sweep.spec
    with WriterLock(db), Store(db) as store:
        register(store, sweep)
        done = done_ids(store, sweep.sweep_id)
        todo = [p for p in sweep.runs if p.run_id not in done]
        skipped = len(sweep.runs) - len(todo)
        console.print(
            f"sweep {spec.name} ({sweep.sweep_id}): {len(sweep.runs)} "
            f"runs, {skipped} done, {len(todo)} to run into {db}",
            soft_wrap=True,
        )
        if not todo:
            return SweepOutcome(
                len(sweep.runs), skipped, 0, 0, Timings(), 0.0, time.perf_counter() - t0
            )
        plans = {p.run_id: p for p in todo}
        started: set[str] = set()
        finished: set[str] = set()

        def starting(shard: ShardSpec) -> None:
            mark_running(store, sweep.sweep_id, [plans[r] for r in shard.run_ids])
            started.update(shard.run_ids)

        timings, store_seconds, written, n_shards = Timings(), 0.0, 0, 0
        cluster = None
        try:
            with terminal.progress(console, remaining=True) as progress:
                runs_bar = progress.add_task(
                    "runs", total=len(sweep.runs), completed=skipped
                )
                if scheduler is None:
                    shards = make_shards(todo, shard_runs, spec.populations, device)
                    results = _local(shards, starting, progress)
                else:
                    from .dask import DaskCluster

                    cluster = DaskCluster(scheduler)
                    size = shard_runs
                    if size is None:
                        spread = math.ceil(len(todo) / max(1, cluster.workers()))
                        size = min(fill_runs(todo[0]), spread)
                    shards = make_shards(todo, size, spec.populations)
                    results = cluster.results(shards, starting)
                for result in results:
                    n_shards += 1
                    timings += result.timings
                    t1 = time.perf_counter()
                    ids = [run.run_id for run in result.runs]
                    written += write_runs(
                        store, sweep.sweep_id, [plans[i] for i in ids], result
                    )
                    finished.update(ids)
                    progress.advance(runs_bar, len(ids))
                    store_seconds += time.perf_counter() - t1
                    progress.console.print(
                        f"shard {result.shard_id}: {len(result.runs)} runs, "
                        f"{result.launches} launches on {result.device} "
                        f"({result.worker}, {result.host}) in "
                        f"{result.timings.wall:.1f} s",
                        soft_wrap=True,
                    )
        except BaseException:
            # the first failure is the one to report: on a full disk this
            # may fail too (the runs then stay 'running': either continues)
            with contextlib.suppress(StickleError, OSError):
                mark_interrupted(store, sorted(started - finished))
            raise
        finally:
            if cluster is not None:
                cluster.close()
    return SweepOutcome(
        len(sweep.runs),
        skipped,
        written,
        n_shards,
        timings,
        store_seconds,
        time.perf_counter() - t0,
    )
