"""Your own optimiser: a problem any ask/tell library drives, and its runs
stored as the built-in strategies' are.

`Problem(body, world, ns)` is the evaluator on flat vectors: a candidate is a
row of `X` (n, dim), dim = n_dof * ns * 2, read as the genome (n_dof, ns, 2)
(joint, sine, then amplitude and phase; `genomes(X)` and `flat(genomes)` map
one onto the other). `evaluate(X)` gives the metres each candidate travels in
+x, (n,), to maximise; `loss(X)` is its negative, for a minimiser. Every call
is one engine launch, whatever n: batch as much as the optimiser allows.

`Recorder(path, problem, optimiser=...)` stores an outside optimiser's run in
a results file through its one writer (stickles.results.write): each
`generation(X, fitness)` is one transaction, its statistics, best genome,
population and fitness, so `stickles show`, `replay`, `plot` and `export`
read it as they read a strategy's run. Its stored strategy is "external"
(stickles.strategies.registry.EXTERNAL): `evolve --resume` refuses it
(`resume_hint`), since stickles cannot run another library's optimiser.
A generation may carry the optimiser's state as plain data
(stickles.results.plain), kept in the run's checkpoint; `Recorder(path,
problem, optimiser, resume=True)` reopens the run, its `state` the last one
handed, so the optimiser's own script continues it.
`Recorder.into` records a sweep's run that its driver has made (a cell run
by an outside optimiser, stickles.sweep.outside) into the sweep's file.
"""

import contextlib
import dataclasses
import json
import math
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from .config import Experiment, Setup, resolve, with_overrides
from .engines import DEFAULT_ENGINE, Job, get_engine
from .errors import StickleError
from .limits import Work, check_frames, check_work
from .outputs import check_folder, check_store
from .results.lock import WriterLock, lock_path
from .results.plain import from_plain, to_plain
from .results.provenance import collect
from .results.records import Checkpoint, GenerationStats, OnGeneration, RunInfo
from .results.store import DB_NAME, Store, open_store, store_path
from .results.write import RunSlice
from .strategies.base import state_of, to_genomes
from .strategies.ga import random_genomes
from .strategies.options import PAPER_MUTATION_SD, External
from .strategies.registry import EXTERNAL


class Problem:
    """A body in a world with NS sines a joint, as an optimiser sees it.

    body, world: shipped names or .toml files, as the command line takes
    them; frames: the world's frames, if not its own; engine, precision,
    device: as `stickles evolve` takes them (the defaults are its own).

    Scale: generation 0 of the paper's GA draws amplitudes from uniform
    [-0.15, 0.15] (in the joint's units) and phases from [0, 1) (turns);
    `x0(seed)` is one such draw and `sigma0` = 0.15 / sqrt(3), the spread of
    the paper's mutation. A phase wraps: phase p and p + 1 are the same
    controller, so `bounds` gives the phases [0, 1) for an optimiser that
    needs a box, and a point outside it is wrapped, never refused; the
    amplitudes have no bound of their own (the box gives them +-`amplitude`).
    """

    def __init__(
        self,
        body: str = "stickle",
        world: str = "rotating",
        ns: int = 3,
        frames: int | None = None,
        engine: str = DEFAULT_ENGINE,
        precision: str | None = None,
        device: str | None = None,
    ):
        overrides: dict[str, Any] = {
            "body": str(body),
            "world": str(world),
            "controller.ns": ns,
            "engine": engine,
        }
        if precision is not None:
            overrides["precision"] = precision
        exp = with_overrides(Experiment(), overrides, "Problem")
        setup = resolve(exp, "Problem")
        if frames is not None:
            check_frames(frames, "Problem")
            setup = dataclasses.replace(setup, world=setup.world.with_frames(frames))
        self._start(setup, device)

    @classmethod
    def of(cls, setup: Setup, device: str | None = None) -> "Problem":
        """The problem of a resolved configuration (a sweep's cell): its
        body, world, NS, engine and precision.

        Args:
            setup: What `stickles.config.load_experiment` returns.
            device: The OpenCL device, as `stickles evolve` takes it.
        """
        problem = cls.__new__(cls)
        problem._start(setup, device)
        return problem

    def _start(self, setup: Setup, device: str | None) -> None:
        exp = setup.experiment
        self.engine = get_engine(exp.engine, exp.precision, device=device)
        exp = dataclasses.replace(exp, precision=self.engine.precision)
        self.setup = dataclasses.replace(setup, experiment=exp)
        self.body, self.world = setup.body, setup.world
        self.ns = exp.controller.ns
        self.shape = (self.body.n_dof, self.ns, 2)  # one genome
        self.dim = math.prod(self.shape)
        self.sigma0 = PAPER_MUTATION_SD
        self.eval_seconds = 0.0  # spent in the engine, over every call

    def __repr__(self) -> str:
        return (
            f"Problem({self.body.name!r}, {self.world.name!r}, ns={self.ns}, "
            f"dim={self.dim}, engine={self.setup.experiment.engine!r})"
        )

    @property
    def expected(self) -> str:
        return (
            f"(n, {self.dim}) (n candidates of {self.body.n_dof} joints x "
            f"{self.ns} sines x amplitude, phase)"
        )

    def checked(self, X: Any, what: str = "X") -> np.ndarray:
        """X as float64 (n, dim), n >= 1; anything else (another shape, a
        dtype that is not a real number, NaN or infinity) is one error
        naming the expected shape."""
        a = np.asarray(X)
        if a.dtype.kind not in "fiu":
            raise StickleError(
                f"{what} must be an array of real numbers of shape {self.expected}, "
                f"got dtype {a.dtype}"
            )
        if a.ndim != 2 or a.shape[1] != self.dim or a.shape[0] < 1:
            raise StickleError(f"{what} must have shape {self.expected}, got {a.shape}")
        a = a.astype(np.float64)
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            raise StickleError(
                f"{what} must be finite: row {int(np.argmax(bad))} holds NaN or "
                f"infinity (shape {self.expected})"
            )
        return a

    def genomes(self, X: Any) -> np.ndarray:
        """Rows of X (n, dim) as genomes (n, n_dof, ns, 2), phases wrapped
        into [0, 1)."""
        n_dof, ns, _ = self.shape
        return to_genomes(self.checked(X), n_dof, ns)

    def flat(self, genomes: Any, what: str = "genomes") -> np.ndarray:
        """Genomes (n, n_dof, ns, 2) as rows (n, dim): `genomes`'s inverse;
        another shape or a dtype that is not a real number is one error
        naming the expected shape."""
        g = np.asarray(genomes)
        expected = f"(n, {', '.join(map(str, self.shape))})"
        if g.dtype.kind not in "fiu":
            raise StickleError(
                f"{what} must be an array of real numbers of shape {expected}, "
                f"got dtype {g.dtype}"
            )
        if g.ndim != 4 or g.shape[1:] != self.shape:
            raise StickleError(f"{what} must have shape {expected}, got {g.shape}")
        return g.astype(np.float64).reshape(g.shape[0], self.dim)

    def x0(self, seed: int = 0) -> np.ndarray:
        """A start point (dim,) drawn as the paper's generation 0 draws a
        genome (numpy's Generator of `seed`)."""
        n_dof, ns, _ = self.shape
        rng = np.random.default_rng(seed)
        return random_genomes(rng, 1, n_dof, ns, 0.15).reshape(self.dim)

    def bounds(self, amplitude: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (dim,): amplitudes in [-amplitude, amplitude],
        phases in [0, 1) (they wrap: see the class's doc)."""
        lower = np.zeros(self.shape)
        upper = np.ones(self.shape)
        lower[..., 0], upper[..., 0] = -amplitude, amplitude
        return lower.reshape(self.dim), upper.reshape(self.dim)

    def evaluate(self, X: Any) -> np.ndarray:
        """Metres travelled in +x by each candidate, (n,) float64, to
        maximise: one launch of the engine for all n rows of X (n, dim)."""
        g = self.genomes(X)
        n_dof, ns, _ = self.shape
        body = self.body
        check_work(
            Work(g.shape[0], self.world.frames, ns, n_dof, body.n_vertices),
            "Problem.evaluate",
        )
        t0 = time.perf_counter()
        fitness = self.engine.evaluate(Job(g, body, self.world)).fitness
        self.eval_seconds += time.perf_counter() - t0
        return np.array(fitness, dtype=np.float64)

    def loss(self, X: Any) -> np.ndarray:
        """-evaluate(X): for an optimiser that minimises."""
        return -self.evaluate(X)


class Recorder:
    """`with Recorder(path, problem, optimiser="pycma") as rec:` then
    `rec.generation(X, fitness)` once a generation stores an outside
    optimiser's run.

    path: a run folder (new or empty: it gets run.db) or a results file
    ending in .db (created, or a run added to it). optimiser, settings: the
    optimiser's name and settings (JSON-able), stored as given in the run's
    configuration (strategy "external"). generations: how many the run plans
    (None: as many as are told). Each generation is committed on its own,
    so an exception or Ctrl-C keeps those told before it (the run is then
    'interrupted'; 'done' after a clean exit).

    What an optimiser's code may read: `seed`, `planned` (the generations
    planned, or None), `settings`, `population` (the stickles a generation:
    a sweep's cell plans it; else the largest told so far), `generations`
    (told so far, those stored before included) and `state` (the state the
    last generation was told with, as stored: see `generation`; or None).

    resume=True reopens the outside run stored at `path` (a run folder or a
    results file; in a file of several runs, the one called `name`) to tell
    it further generations: it must be an outside run of this `optimiser`,
    recorded with this problem's body, world (its frames too), NS, engine
    and precision, and with `settings` and `seed` where they are given (else
    the stored ones are kept); anything else is one error. Its `state` and
    `generations` say where the optimiser's script goes on from.
    """

    state: Any

    def __init__(
        self,
        path: str | Path,
        problem: Problem,
        optimiser: str,
        settings: dict[str, Any] | None = None,
        generations: int | None = None,
        seed: int | None = None,
        name: str | None = None,
        resume: bool = False,
    ):
        given = None if settings is None else _json_settings(settings)
        if resume:
            self._reopen(
                Path(path), problem, str(optimiser), given, generations, seed, name
            )
            return
        settings = given or {}
        seed = 0 if seed is None else seed
        self._begin(problem, str(optimiser), settings, generations, seed)
        self._check_config(1, generations or 1)
        path = Path(path)
        if path.suffix.lower() == ".db":
            self.db = check_store(path, "Recorder")
        else:
            check_folder(path, "Recorder")
            if path.is_dir() and any(
                p.name != lock_path(path / DB_NAME).name for p in path.iterdir()
            ):
                raise StickleError(
                    f"Recorder {path}: already exists and is not empty: choose "
                    "another folder (or a results file ending in .db)"
                )
            self.db = path / DB_NAME
        self.name = name or (path.stem if path.suffix.lower() == ".db" else path.name)
        self.run_id = uuid.uuid4().hex

    def _reopen(
        self,
        path: Path,
        problem: Problem,
        optimiser: str,
        settings: dict[str, Any] | None,
        generations: int | None,
        seed: int | None,
        name: str | None,
    ) -> None:
        """The stored outside run at `path`, checked to be one this recorder
        may continue (see the class's doc), at its last stored generation."""
        where = f"Recorder {path}: cannot resume it"
        self.db = store_path(path)
        with open_store(self.db) as store:
            info = _the_run(store, name, where)
            setup = Setup.from_json(info.config, f"{self.db}: run {info.run_id}")
            told = len(store.generations(info.run_id))
            cp = store.checkpoint(info.run_id)
        exp = setup.experiment
        ext = exp.external
        if exp.strategy != EXTERNAL:
            raise StickleError(
                f"{where}: its run is strategy {exp.strategy!r}'s, not an outside "
                f"optimiser's (continue it with `stickles evolve --resume {path}`)"
            )
        if info.sweep_id is not None:
            raise StickleError(
                f"{where}: its run is a sweep's cell (running the sweep again "
                "runs it again)"
            )
        mismatch = _mismatch(setup, problem)
        if ext.optimiser != optimiser:
            mismatch = f"optimiser {ext.optimiser!r}, not {optimiser!r}"
        elif settings is not None and settings != ext.settings:
            mismatch = f"settings {ext.settings}, not {settings}"
        elif seed is not None and seed != info.seed:
            mismatch = f"seed {info.seed}, not {seed}"
        elif generations is not None and generations < told:
            mismatch = f"{told} generations already, more than {generations}"
        if mismatch:
            raise StickleError(f"{where}: it was recorded with {mismatch}")
        planned = generations
        if planned is None and exp.total_generations > told:
            planned = exp.total_generations
        self._begin(problem, optimiser, ext.settings, planned, info.seed)
        self.name, self.run_id = info.name, info.run_id
        self.population, self.generations = ext.population, told
        self._first, self._resumed = told, True
        self.state = _stored_state(cp, told, f"{self.db}: run {info.run_id}")

    @classmethod
    def into(
        cls,
        store: Store,
        run_id: str,
        problem: Problem,
        on_generation: OnGeneration | None = None,
        populations: bool = True,
    ) -> "Recorder":
        """A recorder of run `run_id` that the open `store` (its writer's lock
        held) holds already, with the configuration of `problem.setup`: a
        sweep's cell (stickles.sweep.outside). Every generation must have
        the configuration's population, and no more than its generations
        are told; the recorder neither opens nor closes the store, nor sets
        the run's status.

        Args:
            store: The open results file.
            run_id: The run's id in it.
            problem: The run's problem (`Problem.of` its configuration).
            on_generation: Called as on_generation(run_id, generation,
                stats) once each generation is written.
            populations: Keep each generation's population (False: its
                best genome only, as a sweep keeps its runs').
        """
        setup = problem.setup
        exp = setup.experiment
        ext = exp.external
        rec = cls.__new__(cls)
        rec._begin(
            problem, ext.optimiser, ext.settings, exp.total_generations, exp.seed
        )
        rec.db, rec.name, rec.run_id = store.path, run_id, run_id
        rec.population = ext.population
        rec._fixed, rec._store, rec._on_generation = setup, store, on_generation
        rec._populations = populations
        return rec

    def _begin(
        self,
        problem: Problem,
        optimiser: str,
        settings: dict[str, Any],
        planned: int | None,
        seed: int,
    ) -> None:
        self.problem, self.settings = problem, settings
        self.optimiser, self.planned, self.seed = optimiser, planned, seed
        self.generations = 0  # told so far
        self.population = 1
        self.state = None  # the last generation's state, as stored
        self._first = 0  # the first generation this session tells
        self._resumed = False  # a stored run reopened (resume=True)
        self._lock: WriterLock | None = None
        self._store: Store | None = None
        self._on_generation: OnGeneration | None = None
        self._fixed: Setup | None = None  # a sweep's cell: its configuration
        self._populations = True  # each generation's population kept
        self._clock = time.perf_counter()
        self._eval_mark = problem.eval_seconds

    def _config(self, population: int, generations: int) -> Setup:
        if self._fixed is not None:
            return self._fixed
        setup = self.problem.setup
        exp = dataclasses.replace(
            setup.experiment,
            strategy=EXTERNAL,
            seed=self.seed,
            generations=generations,
            external=External(self.optimiser, population, self.settings),
        )
        return dataclasses.replace(setup, experiment=exp)

    def _check_config(self, population: int, generations: int) -> Setup:
        setup = self._config(population, generations)
        Setup.from_json(setup.to_json(), "Recorder")  # checked as it is read back
        return setup

    def __enter__(self) -> "Recorder":
        if self._fixed is not None:
            return self
        self.db.parent.mkdir(parents=True, exist_ok=True)
        self._lock = WriterLock(self.db).acquire()
        try:
            self._store = Store(self.db)
            if self._resumed:
                if len(self._store.generations(self.run_id)) != self.generations:
                    raise StickleError(
                        f"Recorder {self.db}: its run {self.name!r} was written "
                        "to since it was reopened: reopen it"
                    )
                self._store.set_status(self.run_id, "running")
            else:
                exp = self._config(1, self.planned or 1)
                self._store.create_run(
                    self.run_id,
                    self.name,
                    exp.to_json(),
                    self.seed,
                    exp.experiment.engine,
                    str(exp.experiment.precision),
                )
        except BaseException:
            self._close()
            raise
        self._clock = time.perf_counter()
        self._eval_mark = self.problem.eval_seconds
        return self

    def __exit__(self, kind, *rest) -> None:
        if self._fixed is not None:
            return
        try:
            if self._store is not None:
                status = "done" if kind is None else "interrupted"
                with contextlib.suppress(StickleError, OSError):
                    self._store.set_status(self.run_id, status)
        finally:
            self._close()

    def _close(self) -> None:
        if self._store is not None:
            self._store.close()
            self._store = None
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def _checked(
        self, X: Any, fitness: Any, state: Any
    ) -> tuple[np.ndarray, np.ndarray, Any]:
        """The genomes (n, n_dof, ns, 2), fitness (n,) and state (as plain
        data, or None) of a generation, or one error naming what is wrong."""
        p = self.problem
        a = np.asarray(X)
        if a.ndim == 4:
            a = p.flat(a, "Recorder.generation: genomes")
        n_dof, ns, _ = p.shape
        genomes = to_genomes(p.checked(a, "Recorder.generation: X"), n_dof, ns)
        f = np.asarray(fitness)
        n = genomes.shape[0]
        if f.dtype.kind not in "fiu" or f.shape != (n,):
            raise StickleError(
                f"Recorder.generation: fitness must be {n} numbers, shape ({n},), "
                f"one for each row of X; got shape {f.shape}, dtype {f.dtype}"
            )
        f = f.astype(np.float64)
        if not np.isfinite(f).all():
            raise StickleError(
                "Recorder.generation: fitness must be finite: entry "
                f"{int(np.argmax(~np.isfinite(f)))} is {f[~np.isfinite(f)][0]}"
            )
        if self._fixed is not None and n != self.population:
            raise StickleError(
                f"Recorder.generation: the sweep's cell plans {self.population} "
                f"stickles a generation (external.population), got {n}"
            )
        if self._fixed is not None and self.generations >= (self.planned or 0):
            raise StickleError(
                f"Recorder.generation: the sweep's cell plans {self.planned} "
                "generations, all told already"
            )
        if state is None:
            return genomes, f, None
        if self._fixed is not None:
            raise StickleError(
                "Recorder.generation: a sweep's cell keeps no optimiser state (a "
                "cell cut short runs again from generation 0): tell it no state"
            )
        return genomes, f, to_plain(state, "Recorder.generation: state")

    def generation(self, X: Any, fitness: Any, state: Any = None) -> GenerationStats:
        """Store one generation: X (n, dim) the candidates the optimiser was
        handed (or genomes (n, n_dof, ns, 2)), fitness (n,) their metres (as
        `Problem.evaluate` gave them: to maximise). Returns its statistics;
        a bad input is one error and stores nothing.

        state: the optimiser's state after this generation, as data (dicts,
        lists, numbers, strings, numpy arrays: stickles.results.plain says
        exactly what), kept in the run's checkpoint (replacing the one
        before) for `Recorder(..., resume=True)` to give back as `state`;
        None keeps none (a resumed run then gets `state` None). Never
        pickled: an object that is not such data is one error."""
        if self._store is None:
            raise StickleError("Recorder.generation: use the recorder in a `with`")
        genomes, f, plain = self._checked(X, fitness, state)
        p = self.problem
        n = genomes.shape[0]
        now = time.perf_counter()
        eval_seconds = min(p.eval_seconds - self._eval_mark, now - self._clock)
        gen = self.generations
        stats = GenerationStats.of(
            gen, f, eval_seconds, now - self._clock - eval_seconds
        )
        population = max(self.population, n)
        told = gen + 1
        setup = self._config(population, max(told, self.planned or 0))
        best = (genomes[stats.best_index],)
        kept = ((genomes, f),) if self._populations else None
        cp = None
        if plain is not None:
            held = {"optimiser": self.optimiser, "state": plain}
            cp = Checkpoint(told, genomes, {"strategy": EXTERNAL, **FORMAT, **held})
        one = RunSlice(self.run_id, (stats,), best, kept, (), cp)
        with self._store.writing() as w:
            w.write([one])
            if self._fixed is None:
                w.set_config(self.run_id, setup.to_json())
            if gen == self._first:
                w.provenance([(self.run_id, gen, collect(p.engine))])
        self.generations, self.population = told, population
        self.state = None if plain is None else from_plain(plain, "state")
        self._clock, self._eval_mark = time.perf_counter(), p.eval_seconds
        if self._on_generation is not None:
            self._on_generation(self.run_id, gen, stats)
        return stats


# an outside run's checkpoint: {"strategy": EXTERNAL, "format": 1, "optimiser":
# its name, "state": the state as plain data}, its population the genomes of
# the generation it follows (the optimiser's state is what resumes it)
FORMAT = {"format": 1}


def resume_hint(path: Path, optimiser: str) -> str:
    """How a stored outside run is continued (for `evolve --resume`'s error):
    from the optimiser's own script, which stickles cannot run."""
    folder = path.parent if path.name == DB_NAME else path
    return (
        f"its strategy is {EXTERNAL!r}: {optimiser} drove it outside stickles, "
        "which cannot continue another optimiser's search; continue it from "
        f"the script that drove it, with stickles.Recorder({str(folder)!r}, "
        f"problem, optimiser={optimiser!r}, resume=True)"
    )


def _json_settings(settings: Any) -> dict[str, Any]:
    """An optimiser's settings as they read back from the file (a dict of
    JSON data), or one error."""
    try:
        return json.loads(json.dumps(dict(settings), allow_nan=False))
    except (TypeError, ValueError) as e:
        raise StickleError(f"Recorder: settings must be JSON data ({e})") from None


def _the_run(store: Store, name: str | None, where: str) -> RunInfo:
    """The file's only run, or its run called `name`; else one error."""
    runs = store.runs()
    named = [r for r in runs if name is None or r.name == name]
    if len(named) == 1:
        return named[0]
    names = ", ".join(repr(r.name) for r in runs[:5]) + (
        ", ..." if len(runs) > 5 else ""
    )
    if not named:
        raise StickleError(f"{where}: it holds no run called {name!r} ({names})")
    raise StickleError(
        f"{where}: it holds {len(named)} runs"
        + (f" called {name!r}" if name else f" ({names}): name one with name=")
    )


def _mismatch(stored: Setup, problem: Problem) -> str:
    """How a stored run's problem differs from `problem` ("" where it does
    not): body, world (frames too), NS, engine, precision."""
    was, now = json.loads(stored.to_json()), json.loads(problem.setup.to_json())
    a, b = stored.experiment, problem.setup.experiment
    body = f"body {stored.body.name!r} ({stored.body.n_dof} joints)"
    other = f"body {problem.body.name!r} ({problem.body.n_dof} joints)"
    world = f"world {stored.world.name!r} ({stored.world.frames} frames)"
    w2 = f"world {problem.world.name!r} ({problem.world.frames} frames)"
    dim = stored.body.n_dof * a.controller.ns * 2
    for differ, it, this in (
        (was["body"] != now["body"], body, other),
        (was["world"] != now["world"], world, w2),
        (
            a.controller.ns != problem.ns,
            f"NS {a.controller.ns} (dim {dim})",
            f"NS {problem.ns} (dim {problem.dim})",
        ),
        (a.engine != b.engine, f"engine {a.engine!r}", f"{b.engine!r}"),
        (a.precision != b.precision, f"precision {a.precision}", f"{b.precision}"),
    ):
        if differ:
            same = " (the same name, another definition)" if it == this else ""
            return f"{it}{same}, not this problem's {this}"
    return ""


def _stored_state(cp: Checkpoint | None, told: int, what: str) -> Any:
    """The state an outside run's checkpoint holds, checked to follow its
    last generation (`told` stored), or None where it has none."""
    if cp is None:
        return None
    d = state_of(cp, EXTERNAL, FORMAT["format"])
    if "state" not in d:
        raise StickleError(f"{what}: its checkpoint holds no state (it is damaged)")
    if cp.next_gen != told:
        raise StickleError(
            f"{what}: its checkpoint follows generation {cp.next_gen - 1}, not "
            f"its last stored ({told - 1}): the file is damaged"
        )
    return from_plain(d["state"], f"{what}: its stored state")
