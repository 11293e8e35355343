"""The driver: a run of a strategy (the paper's GA by default), stored
generation by generation.

`Run` is one stored run's generation step, separated from evaluation:
`ask()` gives the genomes, the caller evaluates them (alone, or together with
other runs' populations in one engine call), and `tell(evaluation,
eval_seconds)` tells the run's strategy the engine's Evaluation (the step of
stickles.strategies.stepper, which a sweep's runs take too) and commits this
generation to the store. `evolve` and `resume` loop that with one engine, a
progress bar and a line per generation.
"""

import contextlib
import dataclasses
import logging
import time
import uuid
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from . import terminal
from .config import Setup
from .engines import Job, get_engine
from .engines.base import Evaluation, TimedEngine
from .errors import StickleError
from .figures.figure7 import plot_best_by_generation
from .labels import plural
from .limits import check_setup
from .outputs import FIGURE, check_file, check_folder, check_store
from .problem import resume_hint
from .results.lock import WriterLock, lock_path
from .results.provenance import collect
from .results.records import GenerationStats, OnGeneration
from .results.store import DB_NAME, Store, open_store, store_path
from .strategies.base import pickled_checkpoint
from .strategies.registry import EXTERNAL, make_strategy
from .strategies.stepper import Stepper
from .sweep.resumed import finish_sweep_run, sweep_keeps_populations

log = logging.getLogger(__name__)

RUNS_DIR = Path("runs")
PLOT_NAME = "best-by-generation.png"


class Run:
    """One run in a store: its setup and its generation step (a `Stepper`),
    each generation committed to the store.

    Args:
        store: The results file, open for writing.
        run_id: The run's id in it.
        setup: The run's experiment, body and world.
        stepper: The run's generation step.
    """

    def __init__(self, store: Store, run_id: str, setup: Setup, stepper: Stepper):
        self.store = store
        self.run_id = run_id
        self.setup = setup
        self.stepper = stepper
        self.keep_populations = True  # False: each generation's best genome only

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
        return cls(store, run_id, setup, Stepper.start(setup))

    @classmethod
    def open(
        cls, store: Store, run_id: str | None = None, rebuild: bool = False
    ) -> "Run":
        """A stored run, at its checkpoint (the next unfinished generation).
        rebuild: an older stickles' pickled CMA-ES checkpoint is rebuilt from
        the run's stored scores (without it, it is refused)."""
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        try:
            exp = setup.experiment
            if exp.strategy == EXTERNAL and info.sweep_id is None:
                raise StickleError(resume_hint(store.path, exp.external.optimiser))
            strategy = make_strategy(setup)
            cp = store.checkpoint(info.run_id)
            if cp is None:
                state = strategy.init(setup.experiment.seed)
            elif pickled_checkpoint(cp):
                if not rebuild:
                    raise StickleError(
                        "its CMA-ES checkpoint is a Python pickle (from an older "
                        "stickles) and a pickle can run any code, so it is not "
                        "loaded; continue with `stickles evolve --resume "
                        f"{store.path} --run-id {info.run_id} --rebuild-state` "
                        "(the state rebuilt from the run's stored scores)"
                    )
                state = _rebuilt(store, info.run_id, strategy, cp, info.seed)
            else:
                state = strategy.restore(cp)
        except StickleError as e:
            raise StickleError(f"{store.path}: run {info.run_id}: {e}") from None
        total = setup.experiment.total_generations
        return cls(
            store, info.run_id, setup, Stepper(strategy, state, setup.body, total)
        )

    @property
    def generation(self) -> int:
        """The generation that `ask` gives (= the number finished)."""
        return self.stepper.generation

    @property
    def done(self) -> bool:
        return self.stepper.done

    def ask(self) -> np.ndarray:
        """The genomes of the current generation (population, n_dof, ns, 2)."""
        if self.done:
            raise StickleError(f"run {self.run_id} has finished all its generations")
        return self.stepper.ask()

    def tell(self, evaluation: Evaluation, eval_seconds: float) -> GenerationStats:
        """Tell the asked genomes' evaluation (`Stepper.tell`) and commit the
        generation with its checkpoint (and archive step) in one transaction;
        a failed commit leaves the run where it was, to be told again.

        Args:
            evaluation: What the engine returned for `ask`'s genomes.
            eval_seconds: The run's seconds of the engine call.
        """
        step = self.stepper.tell(evaluation, eval_seconds)
        self.store.commit_generation(
            self.run_id,
            step.stats,
            step.genomes,
            step.fitness,
            self.stepper.checkpoint(step),
            population=self.keep_populations,
            archive=step.archive,
        )
        self.stepper.advance(step)
        return step.stats


def _rebuilt(store: Store, run_id: str, strategy: Any, cp: Any, seed: int) -> Any:
    """A CMA-ES state replayed from the scores of every stored generation."""
    if not store.has_populations(run_id):
        raise StickleError(
            "its CMA-ES checkpoint is a pickle, which is never loaded, and the "
            "run stored no populations to rebuild its state from: run it again "
            "from its seed (the same seed gives the same run)"
        )
    told = np.stack([store.population(run_id, g)[1] for g in range(cp.next_gen)])
    return strategy.replay(seed, told, cp.population)


def engine_for(setup: Setup, device: str | None = None) -> tuple[Setup, Any]:
    """The setup's engine, and the setup with that engine's precision filled
    in (an experiment's precision None means the engine's default). device:
    an OpenCL device ('P:D' or a name substring) for the opencl engine."""
    exp = setup.experiment
    engine = get_engine(exp.engine, exp.precision, device=device)
    exp = dataclasses.replace(exp, precision=engine.precision)
    where = getattr(getattr(engine, "device", None), "name", "this process")
    log.info("engine %s (%s) on %s", exp.engine, exp.precision, where.strip())
    return dataclasses.replace(setup, experiment=exp), engine


def default_name(setup: Setup) -> str:
    """body-world-nsN-sSEED-YYYYmmdd-HHMMSS."""
    exp = setup.experiment
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return (
        f"{setup.body.name}-{setup.world.name}-ns{exp.controller.ns}"
        f"-s{exp.seed}-{stamp}"
    )


class RunFolderExists(StickleError):
    """`evolve` refused a folder that already holds files."""

    def __init__(self, folder: Path):
        super().__init__(
            f"{folder} already exists and is not empty: resume its run "
            "(stickles.evolve.resume) or choose another folder"
        )
        self.folder = folder


def _summary(stats: GenerationStats, total: int, build: float) -> str:
    width = len(str(total - 1))
    built = f", kernel build {build:.2f} s not counted" if build > 0 else ""
    return (
        f"gen {stats.gen:>{width}}  best {stats.best:7.3f}  "
        f"mean {stats.mean:7.3f}  median {stats.median:7.3f}  "
        f"[dim]eval {1e3 * stats.eval_seconds:.1f} ms{built}[/dim]"
    )


def _timed_evaluate(engine: Any, job: Job) -> tuple[Any, float, float, float | None]:
    """(evaluation, eval seconds, build seconds, kernel seconds or None).

    A kernel built during the call (the first generation's) is timed apart
    and not counted in the eval seconds; kernel seconds: the kernel's own
    time, where the engine measures it.
    """
    t0 = time.perf_counter()
    ev = engine.evaluate(job)
    seconds = time.perf_counter() - t0
    if not isinstance(engine, TimedEngine):
        return ev, seconds, 0.0, None
    build = engine.last_build_seconds
    return ev, seconds - build, build, engine.last_kernel_seconds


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
    plot: Path | None,
    console: Console,
    on_generation: OnGeneration | None,
) -> None:
    """Evaluate, tell, repeat until done; the run is 'interrupted' if anything
    (Ctrl-C included) stops it early, with its finished generations kept.
    plot: where the best-by-generation PNG goes (None: nowhere). The first
    generation evaluated records what produced this session's generations."""
    setup, store = run.setup, run.store
    start = run.generation
    exp = setup.experiment
    store.set_status(run.run_id, "running")
    build, kernel, evaluated = 0.0, None, 0
    try:
        with terminal.progress(console) as progress:
            task = progress.add_task(
                "generations", total=exp.total_generations, completed=run.generation
            )
            while not run.done:
                genomes = run.ask()
                descriptors = run.stepper.descriptors
                job = Job(genomes, setup.body, setup.world, descriptors=descriptors)
                ev, seconds, built, in_kernel = _timed_evaluate(engine, job)
                build, evaluated = build + built, evaluated + 1
                kernel = None if in_kernel is None else (kernel or 0.0) + in_kernel
                stats = run.tell(ev, seconds)
                if stats.gen == start:
                    store.record_provenance(run.run_id, start, collect(engine))
                line = _summary(stats, exp.total_generations, built)
                log.debug("generation %d evaluated in %.3f s", stats.gen, seconds)
                progress.console.print(line, soft_wrap=True)
                progress.advance(task)
                if on_generation is not None:
                    on_generation(run.run_id, stats.gen, stats)
    except BaseException:
        # the first failure is the one to report: a full disk may refuse
        # these too (the status then stays 'running'; resume takes either)
        with contextlib.suppress(StickleError, OSError):
            store.set_status(run.run_id, "interrupted")
            if plot is not None:
                write_plot(store, run.run_id, plot)
        raise
    store.set_status(run.run_id, "done")
    if plot is not None:
        write_plot(store, run.run_id, plot)
    info = store.run(run.run_id)
    n = len(store.generations(run.run_id))
    gen, index, best, _ = store.best(run.run_id)
    console.print(
        f"best {best:.4f} m (generation {gen}, stickle {index})", soft_wrap=True
    )
    kernel_note = ""
    if kernel is not None:
        of = "of it" if evaluated == n else f"in the {evaluated} just run"
        kernel_note = f" (kernel {kernel:.2f} s {of})"
    build_note = f"; kernel build {build:.2f} s, not counted" if build > 0 else ""
    console.print(
        f"time over {n} generation{'s' if n != 1 else ''}: eval "
        f"{info.kernel_seconds:.2f} s{kernel_note}, host {info.host_seconds:.2f} s "
        f"({exp.engine}, {exp.precision}){build_note}",
        soft_wrap=True,
    )
    wrote = f"{plot} and {store.path}" if plot is not None else f"{store.path}"
    console.print(f"wrote {wrote}", soft_wrap=True)


def _refuse_existing(folder: Path) -> None:
    """A run folder must be new or empty (a stale lock file aside)."""
    if not folder.exists():
        return
    if not folder.is_dir():
        raise StickleError(f"--out {folder}: is a file, not a folder")
    if all(p.name == lock_path(folder / DB_NAME).name for p in folder.iterdir()):
        return
    raise RunFolderExists(folder)


def evolve(
    setup: Setup,
    out: str | Path | None = None,
    console: Console | None = None,
    on_generation: OnGeneration | None = None,
    device: str | None = None,
) -> Path:
    """Run an experiment into a new folder (default runs/<default_name>).

    An existing non-empty folder is refused (`RunFolderExists`; resume it
    instead), and so is a folder another process is writing.

    Args:
        setup: What `stickles.config.load_experiment` returns.
        out: The run folder (None: runs/ and `default_name(setup)`).
        console: Where the progress bar and a line per generation go (None:
            nowhere).
        on_generation: Called as on_generation(run_id, generation, stats) once
            each generation is committed (a logger's hook: TensorBoard, W&B,
            MLflow); what it raises stops the run, resumable.
        device: The OpenCL device, 'P:D' or a name substring (opencl only).

    Returns:
        The run folder, holding run.db and best-by-generation.png.
    """
    console = console or Console(quiet=True)
    folder = Path(out) if out is not None else RUNS_DIR / default_name(setup)
    _refuse_existing(folder)
    check_folder(folder, "--out")
    check_setup(setup, f"run {folder}")
    setup, engine = engine_for(setup, device)
    exp = setup.experiment
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise StickleError(f"--out {folder}: cannot create it ({e.strerror})") from None
    with WriterLock(folder / DB_NAME):
        _refuse_existing(folder)
        with Store(folder / DB_NAME) as store:
            run = Run.create(store, setup, folder.name)
            console.print(
                f"run {folder}: {setup.body.name} in {setup.world.name}, "
                f"NS={exp.controller.ns}, seed {exp.seed}, {exp.strategy} "
                f"strategy, {plural(exp.total_generations, 'generation')} on "
                f"{exp.engine} ({exp.precision})",
                soft_wrap=True,
            )
            _drive(run, engine, folder / PLOT_NAME, console, on_generation)
    return folder


def resume(
    folder: str | Path,
    console: Console | None = None,
    on_generation: OnGeneration | None = None,
    device: str | None = None,
    run_id: str | None = None,
    rebuild: bool = False,
) -> Path:
    """Continue a run from its last finished generation; the result is the one
    an uninterrupted run gives. A run folder's plot is redrawn.

    Args:
        folder: A run folder or a results file.
        console: As for `evolve`.
        on_generation: As for `evolve`.
        device: As for `evolve`.
        run_id: The run (or a unique prefix of its id) in a file holding
            several, a sweep's runs included (a sweep's run keeps no populations
            unless its sweep does, and gets its sweep_runs row when it finishes).
        rebuild: Rebuild an older CMA-ES checkpoint from the stored scores (as
            for `Run.open`).

    Returns:
        `folder`, as a Path.
    """
    console = console or Console(quiet=True)
    db = store_path(folder)
    plot = db.parent / PLOT_NAME if db.name == DB_NAME else None
    check_store(db, "--resume")
    if plot is not None:
        check_file(plot, FIGURE, "--resume")
    with WriterLock(db):
        with open_store(db) as reader:  # a finished run: the file stays as it is
            done = Run.open(reader, run_id, rebuild)
            status = reader.run(done.run_id).status
        if done.done or status == "done":  # a sweep's done run has no checkpoint
            console.print(
                f"run {done.run_id} in {db}: all "
                f"{done.setup.experiment.total_generations} generations are done",
                soft_wrap=True,
            )
            return Path(folder)
        with open_store(db, write=True) as store:
            _resume(store, done.run_id, plot, console, on_generation, device, rebuild)
    return Path(folder)


def _resume(
    store: Store,
    run_id: str,
    plot: Path | None,
    console: Console,
    on_generation: OnGeneration | None,
    device: str | None,
    rebuild: bool,
) -> None:
    """The unfinished run `run_id` of `store` (open for writing) to its end."""
    db = store.path
    run = Run.open(store, run_id, rebuild)
    exp = run.setup.experiment
    total = exp.total_generations
    check_setup(run.setup, f"run {run.run_id}")
    engine = get_engine(exp.engine, exp.precision, device=device)
    info = store.run(run.run_id)
    if info.sweep_id is not None:
        run.keep_populations = sweep_keeps_populations(store, info.sweep_id)
    console.print(
        f"run {run.run_id} in {db}: resuming at generation {run.generation} of {total}",
        soft_wrap=True,
    )
    t0 = time.perf_counter()
    _drive(run, engine, plot, console, on_generation)
    if info.sweep_id is not None:
        finish_sweep_run(store, run.run_id, exp.engine, time.perf_counter() - t0)
