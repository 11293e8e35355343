"""Flocks: the runs of a shard that breed alike, stepped as whole arrays.

A flock's runs share the GA's numbers, NS, the body's DOFs and groups (bodies
may differ otherwise, and worlds may) and their number of generations, so
their populations stack into one (runs, n, n_dof, ns, 2) array: selection,
both crossovers, mutation and the statistics of all of them are a handful of
numpy calls (`PaperGA.tell_many`), while each run keeps its own generator and
breeds, bit for bit, the children a lone `stickles evolve` breeds. A run of
another strategy (CMA-ES, OpenAI-ES) is a `SoloFlock`: the same interface,
stepped by its strategy's own ask/tell, as `stickles.evolve.Run` steps it
(a quality-diversity strategy's with each stickle's contact shares, and
each generation's archive step).

A flock starts at generation 0 of its runs' seeds or from their checkpoints
(all at one generation: the checkpoint `stickles.evolve.Run` commits, so a
sweep resumes what `evolve --resume` left and the other way round), and
`drain()` hands over the generations told since the last drain, each run's
with the checkpoint that continues it.
"""

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config import Setup
from ..engines.inputs import check_genomes
from ..results.elites import ArchiveStep
from ..results.store import Checkpoint, GenerationStats
from ..strategies.base import QualityDiversity, generator_state
from ..strategies.ga import PaperGA, generator
from ..strategies.registry import make_strategy


@dataclass(frozen=True)
class RunResult:
    """Generations of a run told since the last drain (G of them, G >= 0),
    the best genome of each, (G, n_dof, ns, 2), if the shard kept them every
    generation's (genomes (n, n_dof, ns, 2), fitness (n,)), and the
    checkpoint that continues the run after them; done: no generation left;
    archives: a quality-diversity run's archive step of each generation."""

    run_id: str
    generations: tuple[GenerationStats, ...]
    best_genomes: np.ndarray
    populations: tuple[tuple[np.ndarray, np.ndarray], ...] | None
    checkpoint: Checkpoint
    done: bool
    archives: tuple[ArchiveStep, ...] = ()


def flock_key(setup: Setup) -> tuple:
    """What runs must share to breed in one flock."""
    exp = setup.experiment
    body = setup.body
    groups = tuple(d.group for d in body.dofs)
    return (exp.ga, exp.controller.ns, groups, exp.total_generations)


class Flock:
    """Runs of one `flock_key`, at generation 0 of their seeds, or at their
    checkpoints (one per run, all of one `next_gen`).

    population: (runs, n, n_dof, ns, 2), the generation to evaluate next.
    """

    descriptors = False  # whether its strategy is told the contact shares

    def __init__(
        self,
        run_ids: list[str],
        setups: list[Setup],
        keep: bool = False,
        checkpoints: list[Checkpoint] | None = None,
    ):
        exp = setups[0].experiment
        self.run_ids = run_ids
        self.setups = setups
        self.ga = PaperGA(exp.ga, setups[0].body, exp.controller.ns)
        if checkpoints is None:
            states = [self.ga.init(s.experiment.seed) for s in setups]
            self.population = np.stack([s.population for s in states])
            self.rngs = [s.rng for s in states]
            self.generation = 0
        else:
            self.population = np.stack([c.population for c in checkpoints])
            self.rngs = [generator(c.rng) for c in checkpoints]
            self.generation = checkpoints[0].next_gen
        self.generations = exp.total_generations
        self.keep = keep
        self._stats: list[list[GenerationStats]] = []
        self._best: list[np.ndarray] = []  # per generation (runs, n_dof, ns, 2)
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []
        self._archives: list[ArchiveStep] = []

    @property
    def size(self) -> int:
        """Stickles of a generation, all runs together."""
        return self.population.shape[0] * self.population.shape[1]

    @property
    def done(self) -> bool:
        return self.generation >= self.generations

    def tell(
        self,
        fitness: np.ndarray,
        eval_seconds: Sequence[float],
        shares: np.ndarray | None = None,
    ) -> float:
        """Score the population (fitness (runs, n)), record the generation and
        breed the next; eval_seconds (runs,): each run's share of the engine
        call; shares: (runs, n, len(GROUPS)) where `descriptors`. Returns the
        seconds this took (each run's host_seconds is its share)."""
        t0 = time.perf_counter()
        fitness = np.asarray(fitness, dtype=np.float64)
        nxt = self.ga.tell_many(self.population, fitness, self.rngs)
        runs = len(self.run_ids)
        best = np.argmax(fitness, axis=1)
        self._best.append(self.population[np.arange(runs), best])
        if self.keep:
            self._kept.append((self.population, fitness))
        host = time.perf_counter() - t0
        self._stats.append(
            GenerationStats.many(
                self.generation, fitness, eval_seconds, [host / runs] * runs
            )
        )
        self.population = nxt
        self.generation += 1
        return host

    def checkpoints(self) -> list[Checkpoint]:
        """Each run's checkpoint now, as `stickles.evolve.Run` commits it."""
        return [
            Checkpoint(self.generation, self.population[r], generator_state(rng))
            for r, rng in enumerate(self.rngs)
        ]

    def drain(self) -> list[RunResult]:
        """Every run's generations told since the last drain, in run order
        (forgotten here once handed over)."""
        runs = len(self.run_ids)
        best = np.stack(self._best, axis=1) if self._best else np.empty((runs, 0))
        out = []
        for r, (run_id, cp) in enumerate(
            zip(self.run_ids, self.checkpoints(), strict=True)
        ):
            pops = None
            if self.keep:
                pops = tuple((g[r], f[r]) for g, f in self._kept)
            stats = tuple(gen[r] for gen in self._stats)
            archives = tuple(self._archives) if self.descriptors else ()
            out.append(RunResult(run_id, stats, best[r], pops, cp, self.done, archives))
        self._stats, self._best, self._kept = [], [], []
        self._archives = []
        return out


class SoloFlock(Flock):
    """One run of any strategy, stepped by its strategy's ask/tell (the
    genomes and states `stickles.evolve.Run` gives a lone run, bit for bit).

    population: (1, n, n_dof, ns, 2), the generation to evaluate next.
    """

    def __init__(
        self,
        run_id: str,
        setup: Setup,
        keep: bool = False,
        checkpoint: Checkpoint | None = None,
    ):
        exp = setup.experiment
        self.run_ids = [run_id]
        self.setups = [setup]
        self.strategy = make_strategy(setup)
        self.descriptors = isinstance(self.strategy, QualityDiversity)
        if checkpoint is None:
            self.state = self.strategy.init(exp.seed)
        else:
            self.state = self.strategy.restore(checkpoint)
        self.generation = self.state.generation
        self.generations = exp.total_generations
        self.keep = keep
        self._stats = []
        self._best = []
        self._kept = []
        self._archives = []
        if not self.done:
            self.population = self._ask()

    def checkpoints(self) -> list[Checkpoint]:
        return [self.strategy.checkpoint(self.state)]

    def _ask(self) -> np.ndarray:
        return check_genomes(self.strategy.ask(self.state), self.setups[0].body)[None]

    def tell(
        self,
        fitness: np.ndarray,
        eval_seconds: Sequence[float],
        shares: np.ndarray | None = None,
    ) -> float:
        """As `Flock.tell`, for the one run: fitness (1, n), shares (1, n,
        len(GROUPS))."""
        t0 = time.perf_counter()
        fitness = np.asarray(fitness, dtype=np.float64)
        qd = self.strategy
        if isinstance(qd, QualityDiversity):
            mine = None if shares is None else shares[0]
            self.state = qd.tell(self.state, fitness[0], mine)
            self._archives.append(qd.archive_step(self.state))
        else:
            self.state = self.strategy.tell(self.state, fitness[0])
        self._best.append(self.population[:, int(np.argmax(fitness[0]))])
        if self.keep:
            self._kept.append((self.population, fitness))
        self.generation += 1
        if not self.done:
            self.population = self._ask()
        host = time.perf_counter() - t0
        self._stats.append(
            GenerationStats.many(self.generation - 1, fitness, eval_seconds, [host])
        )
        return host
