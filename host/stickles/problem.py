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
(stickles.strategies.registry.EXTERNAL): `evolve --resume` refuses it.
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
from .results.provenance import collect
from .results.records import GenerationStats
from .results.store import DB_NAME, Store
from .results.write import RunSlice
from .strategies.base import to_genomes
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
        self.engine = get_engine(exp.engine, exp.precision, device=device)
        exp = dataclasses.replace(exp, precision=self.engine.precision)
        self.setup = dataclasses.replace(setup, experiment=exp)
        self.body, self.world, self.ns = setup.body, setup.world, ns
        self.shape = (self.body.n_dof, ns, 2)  # one genome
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

    def flat(self, genomes: Any) -> np.ndarray:
        """Genomes (n, n_dof, ns, 2) as rows (n, dim): `genomes`'s inverse."""
        g = np.asarray(genomes, dtype=np.float64)
        if g.shape[1:] != self.shape or g.ndim != 4:
            raise StickleError(
                f"genomes must have shape (n, {', '.join(map(str, self.shape))}), "
                f"got {g.shape}"
            )
        return g.reshape(g.shape[0], self.dim).copy()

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
    """

    def __init__(
        self,
        path: str | Path,
        problem: Problem,
        optimiser: str,
        settings: dict[str, Any] | None = None,
        generations: int | None = None,
        seed: int = 0,
        name: str | None = None,
    ):
        self.problem = problem
        self.settings = dict(settings or {})
        try:
            json.dumps(self.settings, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise StickleError(f"Recorder: settings must be JSON data ({e})") from None
        self.planned = generations
        self.optimiser, self.seed = str(optimiser), seed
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
        self.generations = 0  # told so far
        self.population = 1
        self._lock: WriterLock | None = None
        self._store: Store | None = None
        self._clock = 0.0
        self._eval_mark = 0.0

    def _config(self, population: int, generations: int) -> Setup:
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
        self.db.parent.mkdir(parents=True, exist_ok=True)
        self._lock = WriterLock(self.db).acquire()
        try:
            self._store = Store(self.db)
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

    def generation(self, X: Any, fitness: Any) -> GenerationStats:
        """Store one generation: X (n, dim) the candidates the optimiser was
        handed (or genomes (n, n_dof, ns, 2)), fitness (n,) their metres (as
        `Problem.evaluate` gave them: to maximise). Returns its statistics;
        a bad input is one error and stores nothing."""
        if self._store is None:
            raise StickleError("Recorder.generation: use the recorder in a `with`")
        p = self.problem
        a = np.asarray(X)
        if a.ndim == 4 and a.dtype.kind in "fiu":
            a = p.flat(a)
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
        one = RunSlice(self.run_id, (stats,), best, ((genomes, f),), (), None)
        with self._store.writing() as w:
            w.write([one])
            w.set_config(self.run_id, setup.to_json())
            if gen == 0:
                w.provenance([(self.run_id, 0, collect(p.engine))])
        self.generations, self.population = told, population
        self._clock, self._eval_mark = time.perf_counter(), p.eval_seconds
        return stats
