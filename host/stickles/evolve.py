"""The driver: a run of a strategy (the paper's GA by default), stored
generation by generation.

`Run` is one run's generation step, separated from evaluation: `ask()` gives
the genomes, the caller evaluates them (alone, or together with other runs'
populations in one engine call), and `tell(fitness, eval_seconds)` tells the
run's strategy (stickles.strategies) the scores and commits this generation
to the store. `evolve` and `resume` loop
that with one engine, a progress bar and a line per generation.
"""

import dataclasses
import time
import uuid
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

from .config import Setup
from .engines import Job, get_engine
from .errors import StickleError
from .plot import plot_best_by_generation
from .store import DB_NAME, GenerationStats, Store, open_store
from .strategies.registry import make_strategy
from .tables import check_genomes

RUNS_DIR = Path("runs")
PLOT_NAME = "best-by-generation.png"


class Run:
    """One run in a store: its setup, its strategy's state and its generation
    step."""

    def __init__(self, store: Store, run_id: str, setup: Setup, state: Any):
        self.store = store
        self.run_id = run_id
        self.setup = setup
        self.strategy = make_strategy(setup)
        self.state = state
        self._pending: tuple[np.ndarray, float] | None = None

    @classmethod
    def create(
        cls,
        store: Store,
        setup: Setup,
        name: str,
        run_id: str | None = None,
        sweep_id: str | None = None,
    ) -> "Run":
        """A new run at generation 0 (see `engine_for` to resolve precision)."""
        exp = setup.experiment
        if exp.precision is None:
            raise StickleError(
                "a stored run needs a precision: use engine_for(setup) first"
            )
        run_id = run_id or uuid.uuid4().hex
        store.create_run(
            run_id, name, setup.to_json(), exp.seed, exp.engine, exp.precision, sweep_id
        )
        return cls(store, run_id, setup, make_strategy(setup).init(exp.seed))

    @classmethod
    def open(cls, store: Store, run_id: str | None = None) -> "Run":
        """A stored run, at its checkpoint (the next unfinished generation)."""
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        cp = store.checkpoint(info.run_id)
        strategy = make_strategy(setup)
        if cp is None:
            state = strategy.init(setup.experiment.seed)
        else:
            try:
                state = strategy.restore(cp)
            except StickleError as e:
                raise StickleError(f"{store.path}: run {info.run_id}: {e}") from None
        return cls(store, info.run_id, setup, state)

    @property
    def generation(self) -> int:
        """The generation that `ask` gives (= the number finished)."""
        return self.state.generation

    @property
    def done(self) -> bool:
        return self.generation >= self.setup.experiment.total_generations

    def ask(self) -> np.ndarray:
        """The genomes of the current generation (population, n_dof, ns, 2)."""
        if self.done:
            raise StickleError(f"run {self.run_id} has finished all its generations")
        t0 = time.perf_counter()
        genomes = check_genomes(self.strategy.ask(self.state), self.setup.body)
        self._pending = (genomes, time.perf_counter() - t0)
        return genomes

    def tell(self, fitness: np.ndarray, eval_seconds: float) -> GenerationStats:
        """Score the asked genomes (fitness (population,)), let the strategy
        make the next generation and commit this one with its checkpoint in
        one transaction (the strategy leaves the state it is told unchanged,
        so a failed commit can be told again).

        host_seconds of the generation: the time spent in `ask` and `tell`.
        """
        if self._pending is None:
            raise StickleError("tell() needs a preceding ask()")
        t0 = time.perf_counter()
        genomes, ask_seconds = self._pending
        fitness = np.asarray(fitness, dtype=np.float64)
        nxt = self.strategy.tell(self.state, fitness)
        checkpoint = self.strategy.checkpoint(nxt)
        host = ask_seconds + (time.perf_counter() - t0)
        stats = GenerationStats.of(self.generation, fitness, eval_seconds, host)
        self.store.commit_generation(self.run_id, stats, genomes, fitness, checkpoint)
        self.state = nxt
        self._pending = None
        return stats


def engine_for(setup: Setup, device: str | None = None) -> tuple[Setup, Any]:
    """The setup's engine, and the setup with that engine's precision filled
    in (an experiment's precision None means the engine's default). device:
    an OpenCL device ('P:D' or a name substring) for the opencl engine."""
    exp = setup.experiment
    engine = get_engine(exp.engine, exp.precision, device=device)
    exp = dataclasses.replace(exp, precision=engine.precision)
    return dataclasses.replace(setup, experiment=exp), engine


def default_name(setup: Setup) -> str:
    """body-world-nsN-sSEED-YYYYmmdd-HHMMSS."""
    exp = setup.experiment
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return (
        f"{setup.body.name}-{setup.world.name}-ns{exp.controller.ns}"
        f"-s{exp.seed}-{stamp}"
    )


def _summary(stats: GenerationStats, total: int) -> str:
    width = len(str(total - 1))
    return (
        f"gen {stats.gen:>{width}}  best {stats.best:7.3f}  "
        f"mean {stats.mean:7.3f}  median {stats.median:7.3f}  "
        f"[dim]eval {stats.eval_seconds:.2f} s[/dim]"
    )


def write_plot(store: Store, run_id: str, path: Path) -> Path | None:
    """The best-by-generation PNG of a run; None before any generation."""
    gens = store.generations(run_id)
    if not gens:
        return None
    info = store.run(run_id)
    setup = Setup.from_json(info.config)
    exp = setup.experiment
    label = (
        f"{setup.body.name}, {setup.world.name}, NS={exp.controller.ns}, "
        f"seed {exp.seed}"
    )
    return plot_best_by_generation([(label, [g.best for g in gens])], path)


def _drive(
    run: Run,
    engine: Any,
    folder: Path,
    console: Console,
    callback: Callable[[GenerationStats], None] | None,
) -> Path:
    """Evaluate, tell, repeat until done; the run is 'interrupted' if anything
    (Ctrl-C included) stops it early, with its finished generations kept."""
    setup, store = run.setup, run.store
    exp = setup.experiment
    store.set_status(run.run_id, "running")
    columns = (
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    try:
        with Progress(*columns, console=console, transient=True) as progress:
            task = progress.add_task(
                "generations", total=exp.total_generations, completed=run.generation
            )
            while not run.done:
                genomes = run.ask()
                t0 = time.perf_counter()
                ev = engine.evaluate(Job(genomes, setup.body, setup.world))
                stats = run.tell(ev.fitness, time.perf_counter() - t0)
                progress.console.print(
                    _summary(stats, exp.total_generations), soft_wrap=True
                )
                progress.advance(task)
                if callback is not None:
                    callback(stats)
    except BaseException:
        store.set_status(run.run_id, "interrupted")
        write_plot(store, run.run_id, folder / PLOT_NAME)
        raise
    store.set_status(run.run_id, "done")
    plot = write_plot(store, run.run_id, folder / PLOT_NAME)
    info = store.run(run.run_id)
    n = len(store.generations(run.run_id))
    gen, index, best, _ = store.best(run.run_id)
    console.print(
        f"best {best:.4f} m (generation {gen}, stickle {index})", soft_wrap=True
    )
    console.print(
        f"time over {n} generation{'s' if n != 1 else ''}: eval (kernel) "
        f"{info.kernel_seconds:.2f} s, host {info.host_seconds:.2f} s "
        f"({exp.engine}, {exp.precision})",
        soft_wrap=True,
    )
    console.print(f"wrote {plot} and {folder / DB_NAME}", soft_wrap=True)
    return folder


def evolve(
    setup: Setup,
    out: str | Path | None = None,
    console: Console | None = None,
    callback: Callable[[GenerationStats], None] | None = None,
    device: str | None = None,
) -> Path:
    """Run an experiment into a new folder (default runs/<default_name>).

    An existing non-empty folder is refused (resume it instead). callback, if
    given, is called with each committed generation's statistics. Returns the
    run folder, holding run.db and best-by-generation.png.
    """
    console = console or Console()
    folder = Path(out) if out is not None else RUNS_DIR / default_name(setup)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise StickleError(
            f"{folder} already exists: continue it with `stickles evolve --resume "
            f"{folder}` or choose another --out"
        )
    setup, engine = engine_for(setup, device)
    exp = setup.experiment
    folder.mkdir(parents=True, exist_ok=True)
    with Store(folder / DB_NAME) as store:
        run = Run.create(store, setup, folder.name)
        console.print(
            f"run {folder}: {setup.body.name} in {setup.world.name}, "
            f"NS={exp.controller.ns}, seed {exp.seed}, {exp.strategy} strategy, "
            f"{exp.total_generations} generations on {exp.engine} "
            f"({exp.precision})",
            soft_wrap=True,
        )
        return _drive(run, engine, folder, console, callback)


def resume(
    folder: str | Path,
    console: Console | None = None,
    callback: Callable[[GenerationStats], None] | None = None,
    device: str | None = None,
) -> Path:
    """Continue the run in `folder` from its last finished generation; the
    result is the one an uninterrupted run gives."""
    console = console or Console()
    path = Path(folder)
    folder = path if path.is_dir() else path.parent
    with open_store(path) as store:
        run = Run.open(store)
        exp = run.setup.experiment
        engine = get_engine(exp.engine, exp.precision, device=device)
        total = exp.total_generations
        if run.done:
            console.print(f"run {folder}: all {total} generations are done")
        else:
            console.print(
                f"run {folder}: resuming at generation {run.generation} of {total}"
            )
        return _drive(run, engine, folder, console, callback)
