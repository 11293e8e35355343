"""A sweep's plan without running it (`stickles sweep run FILE --dry-run`): its
cells, runs, shards, the stickle-frames they evaluate and an estimated time.

The estimate divides the runs left by the pace of the results file's finished
runs when it has some (as `stickles sweep status` does), else it measures this
device's pace (`stickles.sweep.calibrate`): the stickle-frames left at the rate
of a launch as the sweep's fill it, plus one kernel build, as long as the
calibration's, for each further program the runs left need (engine,
precision, body and NS; the calibration's own build is cached by then).
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..labels import cell_label, duration, plural
from ..results.store import open_store
from ..results.sweeps import done_ids, pace_totals
from ..strategies.budget import evaluations, steady_population
from .calibrate import Pace, calibrate
from .lockstep import LAUNCH_STICKLES, make_shards
from .outside import is_outside
from .spec import RunPlan, Sweep


@dataclass(frozen=True)
class CellPlan:
    """One cell of the grid: its label, runs (one a seed) and their work."""

    label: str
    runs: int
    generations: int
    frames: int
    stickle_frames: int  # over all its runs


@dataclass(frozen=True)
class SweepPlan:
    """What `stickles sweep run` would do with a sweep and a results file."""

    cells: tuple[CellPlan, ...]
    runs: int
    done: int
    shards: int
    stickle_frames: int  # of the runs left
    seconds: float  # estimated, for the runs left
    basis: str  # how `seconds` was estimated
    outside: int = 0  # of the runs left, those an outside optimiser runs


def _stickle_frames(plan: RunPlan) -> int:
    exp = plan.setup.experiment
    total = evaluations(exp, exp.total_generations)
    return int(total[-1]) * plan.setup.world.frames if len(total) else 0


def _finished(db: Path, sweep: Sweep) -> tuple[set[str], float | None, int]:
    """The run ids done in `db`, the mean wall seconds a run and the workers."""
    if not db.exists():
        return set(), None, 0
    with open_store(db) as store:
        done = done_ids(store, sweep.sweep_id)
        pace, workers, *_ = pace_totals(store, sweep.sweep_id)
    return done, pace, workers or 0


def _programs(plans: list[RunPlan]) -> int:
    """Kernel programs the runs build: one per engine, precision, body, NS."""
    return len(
        {
            (p.setup.experiment.engine, p.setup.experiment.precision)
            + (p.setup.body.name, p.setup.experiment.controller.ns)
            for p in plans
        }
    )


def plan_sweep(
    sweep: Sweep,
    db: Path,
    shard_runs: int | None = None,
    device: str | None = None,
    measure: Callable[[RunPlan, int, str | None], Pace] = calibrate,
) -> SweepPlan:
    """The plan of `sweep` into the results file `db` (read, never written).

    Args:
        sweep: What `stickles.sweep.spec.load_sweep` returns.
        db: The results file (need not exist).
        shard_runs: Runs a shard, as for `run_sweep`.
        device: The OpenCL device the runs would use.
        measure: How this device's pace is measured when `db` has no finished
            run: (first run left, stickles a launch, device) to a `Pace`.
    """
    done, pace, workers = _finished(db, sweep)
    by_cell: dict[str, list[RunPlan]] = {}
    for p in sweep.runs:
        by_cell.setdefault(cell_label(p.cell), []).append(p)
    cells = tuple(
        CellPlan(
            label,
            len(plans),
            plans[0].setup.experiment.total_generations,
            plans[0].setup.world.frames,
            sum(_stickle_frames(p) for p in plans),
        )
        for label, plans in by_cell.items()
    )
    todo = [p for p in sweep.runs if p.run_id not in done]
    work = sum(_stickle_frames(p) for p in todo)
    ours = [p for p in todo if not is_outside(p)]  # outside runs: no shard
    shard_list = make_shards(ours, shard_runs, sweep.spec.populations)
    if pace is not None and workers:
        seconds = len(todo) * pace / workers
        basis = f"{pace:.2f} s a run on {workers} worker(s), from {db}"
    elif not todo:
        seconds, basis = 0.0, "nothing left to run"
    else:
        runs = len(shard_list[0].run_ids) if shard_list else 1
        batch = min(LAUNCH_STICKLES, runs * steady_population(todo[0].setup.experiment))
        measured = measure(todo[0], batch, device)
        # the calibration built (and the driver's cache keeps) the first
        builds = _programs(todo) - 1
        seconds = work / measured.rate + builds * measured.build_seconds
        basis = (
            f"measured on {measured.device}: {measured.rate / 1e6:.3g} M "
            f"stickle-frames/s at batch {measured.batch}, and "
            f"{plural(builds, 'more kernel build')} of "
            f"{measured.build_seconds:.1f} s"
        )
    shards = len(shard_list)
    return SweepPlan(
        cells,
        len(sweep.runs),
        len(sweep.runs) - len(todo),
        shards,
        work,
        seconds,
        basis,
        len(todo) - len(ours),
    )


def plan_lines(sweep: Sweep, plan: SweepPlan) -> list[str]:
    """The plan as the lines `--dry-run` prints."""
    cells = plural(len(plan.cells), "cell")
    lines = [f"sweep {sweep.spec.name} ({sweep.sweep_id}): {cells}"]
    for c in plan.cells:
        lines.append(
            f"  {c.label}: {plural(c.runs, 'run')} x "
            f"{plural(c.generations, 'generation')} x "
            f"{c.frames} frames, {_count(c.stickle_frames)} stickle-frames"
        )
    outside = f" and {plural(plan.outside, 'outside run')}" if plan.outside else ""
    lines.append(
        f"{plural(plan.runs, 'run')} ({plan.done} done, {plan.runs - plan.done} to "
        f"run) in {plural(plan.shards, 'shard')}{outside}: "
        f"{_count(plan.stickle_frames)} stickle-frames, about "
        f"{duration(plan.seconds)} ({plan.basis})"
    )
    return lines


def _count(n: int) -> str:
    return f"{n / 1e6:.1f} M" if n >= 10**6 else f"{n:,}"
