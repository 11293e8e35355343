"""A sweep's cell run by an outside optimiser: strategy "external" with an
`external.entry`, "module:function" (imported as Python imports, the
current folder first) or "file.py:function" (a file, from the current
folder). The function is called as

    function(problem, recorder)

with the cell's `stickles.Problem` (its body, world, NS, engine) and a
`stickles.Recorder` into the sweep's results file: it runs
`recorder.planned` generations of `recorder.population` candidates, each
`recorder.generation(X, fitness)`, drawing every random number from
`recorder.seed`. Its generations are written through the file's one writer
(stickles.results.write) as the recorder writes any outside run; once it
has told them all, the run is 'done' with its `sweep_runs` row.

Such a run runs in the sweep's own process, after the shards of its other
runs, its BLAS calls (numpy's linear algebra) on one thread, as our CMA-ES's
are, so that they do not contend with the engine's threads. An outside
optimiser's state is its own, so a run cut short (a kill, a failure) starts
again from generation 0 when the sweep is run again: with its draws from its
seed it makes the generations it would have made.
"""

import importlib
import importlib.util
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ..errors import StickleError
from ..problem import Problem, Recorder
from ..results.records import OnGeneration
from ..results.store import Store
from ..strategies.base import one_blas_thread
from ..strategies.registry import EXTERNAL
from .spec import RunPlan
from .store import mark_running

OUTSIDE = "outside"  # the shard id of an outside run's `sweep_runs` row


def is_outside(plan: RunPlan) -> bool:
    """Whether an outside optimiser runs this run of a sweep."""
    return plan.setup.experiment.strategy == EXTERNAL


def entry_point(plan: RunPlan) -> Callable[[Problem, Recorder], None]:
    """The function that runs an outside run (imported, or its file loaded);
    one error naming the cell when it cannot be found."""
    entry = plan.setup.experiment.external.entry
    where = f"sweep cell {plan.name}: external.entry {entry!r}"
    if not entry:
        raise StickleError(
            f"sweep cell {plan.name}: strategy 'external' needs external.entry, "
            'the "module:function" that runs its outside optimiser'
        )
    module_name, _, name = entry.rpartition(":")
    try:
        if module_name.endswith(".py"):
            path = Path(module_name)
            if not path.is_file():
                raise StickleError(f"{where}: no file {path}")
            spec = importlib.util.spec_from_file_location(path.stem, path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        else:
            if "" not in sys.path and str(Path.cwd()) not in sys.path:
                sys.path.insert(0, str(Path.cwd()))
            module = importlib.import_module(module_name)
    except ImportError as e:
        raise StickleError(f"{where}: cannot import it ({e})") from None
    function = getattr(module, name, None)
    if not callable(function):
        raise StickleError(f"{where}: {module_name} has no function {name!r}")
    return function


def run_outside(
    store: Store,
    sweep_id: str,
    plan: RunPlan,
    device: str | None = None,
    on_generation: OnGeneration | None = None,
    populations: bool = False,
) -> float:
    """Run one outside run of a sweep into its open results file (its lock
    held), from generation 0; returns its wall seconds.

    Args:
        store: The sweep's results file.
        sweep_id: The sweep's id.
        plan: The run (`is_outside`).
        device: The OpenCL device.
        on_generation: Called for each generation once it is written.
        populations: Keep every generation's population (the sweep's
            `populations`; else each generation's best genome).
    """
    run = entry_point(plan)
    t0 = time.perf_counter()
    problem = Problem.of(plan.setup, device)
    mark_running(store, sweep_id, [plan])
    recorder = Recorder.into(store, plan.run_id, problem, on_generation, populations)
    with one_blas_thread():  # the engine's threads have the cores
        run(problem, recorder)
    if recorder.generations != recorder.planned:
        raise StickleError(
            f"sweep cell {plan.name}: {recorder.optimiser} told "
            f"{recorder.generations} of its {recorder.planned} generations"
        )
    wall = time.perf_counter() - t0
    device_name = getattr(problem.engine, "device_name", plan.setup.experiment.engine)
    with store.writing() as w:
        w.set_status([plan.run_id], "done")
        row = (plan.run_id, plan.cell, "local", device_name, OUTSIDE, 1, wall)
        w.add_sweep_runs(sweep_id, [row])
    return wall
