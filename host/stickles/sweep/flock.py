"""Flocks: the runs of a shard that breed alike, stepped as whole arrays.

A flock's runs share the GA's numbers, NS, the body's DOFs and groups (bodies
may differ otherwise, and worlds may) and their number of generations, so
their populations stack into one (runs, n, n_dof, ns, 2) array: selection,
both crossovers, mutation and the statistics of all of them are a handful of
numpy calls (`PaperGA.tell_many`), while each run keeps its own generator and
breeds, bit for bit, the children a lone `stickles evolve` breeds. A run of
another strategy (CMA-ES, OpenAI-ES) is a `SoloFlock`: the same interface,
stepped by its strategy's own ask/tell, as `stickles.evolve.Run` steps it.
"""

import time
from dataclasses import dataclass

import numpy as np

from ..config import Setup
from ..store import GenerationStats
from ..strategies.ga import PaperGA
from ..strategies.registry import make_strategy
from ..tables import check_genomes


@dataclass(frozen=True)
class RunResult:
    """A finished run: its generations (G of them), the best genome of each,
    (G, n_dof, ns, 2), and, if the shard kept them, every generation's
    (genomes (n, n_dof, ns, 2), fitness (n,))."""

    run_id: str
    generations: tuple[GenerationStats, ...]
    best_genomes: np.ndarray
    populations: tuple[tuple[np.ndarray, np.ndarray], ...] | None


def flock_key(setup: Setup) -> tuple:
    """What runs must share to breed in one flock."""
    exp = setup.experiment
    body = setup.body
    groups = tuple(d.group for d in body.dofs)
    return (exp.ga, exp.controller.ns, groups, exp.total_generations)


class Flock:
    """Runs of one `flock_key`, at generation 0 of their seeds.

    population: (runs, n, n_dof, ns, 2), the generation to evaluate next.
    """

    def __init__(self, run_ids: list[str], setups: list[Setup], keep: bool = False):
        exp = setups[0].experiment
        self.run_ids = run_ids
        self.setups = setups
        self.strategy = PaperGA(exp.ga, setups[0].body, exp.controller.ns)
        states = [self.strategy.init(s.experiment.seed) for s in setups]
        self.population = np.stack([s.population for s in states])
        self.rngs = [s.rng for s in states]
        self.generation = 0
        self.generations = exp.total_generations
        self.keep = keep
        self._stats: list[list[GenerationStats]] = []
        self._best: list[np.ndarray] = []  # per generation (runs, n_dof, ns, 2)
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []

    @property
    def size(self) -> int:
        """Stickles of a generation, all runs together."""
        return self.population.shape[0] * self.population.shape[1]

    @property
    def done(self) -> bool:
        return self.generation >= self.generations

    def tell(self, fitness: np.ndarray, eval_seconds: np.ndarray) -> float:
        """Score the population (fitness (runs, n)), record the generation and
        breed the next; eval_seconds (runs,): each run's share of the engine
        call. Returns the seconds this took (each run's host_seconds is its
        share)."""
        t0 = time.perf_counter()
        fitness = np.asarray(fitness, dtype=np.float64)
        nxt = self.strategy.tell_many(self.population, fitness, self.rngs)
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

    def results(self) -> list[RunResult]:
        """Every run's finished generations, in run order."""
        best = np.stack(self._best, axis=1)  # (runs, generations, ...)
        out = []
        for r, run_id in enumerate(self.run_ids):
            pops = None
            if self.keep:
                pops = tuple((g[r], f[r]) for g, f in self._kept)
            out.append(
                RunResult(
                    run_id,
                    tuple(gen[r] for gen in self._stats),
                    best[r],
                    pops,
                )
            )
        return out


class SoloFlock(Flock):
    """One run of any strategy, stepped by its strategy's ask/tell (the
    genomes and states `stickles.evolve.Run` gives a lone run, bit for bit).

    population: (1, n, n_dof, ns, 2), the generation to evaluate next.
    """

    def __init__(self, run_id: str, setup: Setup, keep: bool = False):
        exp = setup.experiment
        self.run_ids = [run_id]
        self.setups = [setup]
        self.strategy = make_strategy(setup)
        self.state = self.strategy.init(exp.seed)
        self.generation = 0
        self.generations = exp.total_generations
        self.keep = keep
        self._stats = []
        self._best = []
        self._kept = []
        self.population = self._ask()

    def _ask(self) -> np.ndarray:
        return check_genomes(self.strategy.ask(self.state), self.setups[0].body)[None]

    def tell(self, fitness: np.ndarray, eval_seconds: np.ndarray) -> float:
        """As `Flock.tell`, for the one run: fitness (1, n)."""
        t0 = time.perf_counter()
        fitness = np.asarray(fitness, dtype=np.float64)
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
