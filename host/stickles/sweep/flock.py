"""Flocks: the runs of a shard that breed alike, stepped as whole arrays.

The runs of a strategy that steps as a flock (the paper's GA: its registry
entry's `flock`) flock together when they share the GA's numbers, NS, the
body's DOFs and groups (bodies may differ otherwise, and worlds may) and
their number of generations, so their populations stack into one (runs, n,
n_dof, ns, 2) array: selection, both crossovers, mutation and the statistics
of all of them are a handful of numpy calls (`PaperGA.tell_many`), while each
run keeps its own generator and breeds, bit for bit, the children a lone
`stickles evolve` breeds. A run of another strategy (CMA-ES, OpenAI-ES,
MAP-Elites, CMA-ME) is a flock of one, stepped by the `Stepper` that steps a
lone run (stickles.strategies.stepper: a quality-diversity strategy told
each stickle's contact shares, and each generation's archive step).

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
from ..engines.base import Evaluation
from ..results.elites import ArchiveStep
from ..results.records import Checkpoint, GenerationStats
from ..strategies.base import generator_state
from ..strategies.ga import PaperGA, generator
from ..strategies.registry import STRATEGIES
from ..strategies.stepper import Stepper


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
    """Runs of one `flock_key` of a strategy that steps as a flock, at
    generation 0 of their seeds, or at their checkpoints (one per run, all
    of one `next_gen`); or one run of any other strategy (its `stepper`).

    population: (runs, n, n_dof, ns, 2), the generation to evaluate next.
    """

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
        self.generations = exp.total_generations
        self.keep = keep
        self._stats: list[list[GenerationStats]] = []
        self._best: list[np.ndarray] = []  # per generation (runs, n_dof, ns, 2)
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []
        self._archives: list[ArchiveStep] = []
        self.stepper: Stepper | None = None
        if STRATEGIES[exp.strategy].flock:
            self.ga = PaperGA(exp.ga, setups[0].body, exp.controller.ns)
            if checkpoints is None:
                states = [self.ga.init(s.experiment.seed) for s in setups]
                self.population = np.stack([s.population for s in states])
                self.rngs = [s.rng for s in states]
                self.generation = 0
            else:
                self.population = np.stack([c.population for c in checkpoints])
                self.rngs = [generator(c.strategy_state) for c in checkpoints]
                self.generation = checkpoints[0].next_gen
        else:
            [setup] = setups
            start = None if checkpoints is None else checkpoints[0]
            self.stepper = Stepper.start(setup, start)
            self.generation = self.stepper.generation
            if not self.done:
                self.population = self.stepper.ask()[None]

    @property
    def descriptors(self) -> bool:
        """Whether its strategy is told the contact shares."""
        return self.stepper is not None and self.stepper.descriptors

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
        runs = len(self.run_ids)
        best = np.argmax(fitness, axis=1)
        self._best.append(self.population[np.arange(runs), best])
        if self.keep:
            self._kept.append((self.population, fitness))
        self.generation += 1
        if self.stepper is None:
            self.population = self.ga.tell_many(self.population, fitness, self.rngs)
            host = time.perf_counter() - t0
            self._stats.append(
                GenerationStats.many(
                    self.generation - 1, fitness, eval_seconds, [host / runs] * runs
                )
            )
            return host
        mine = None if shares is None else shares[0]
        step = self.stepper.tell(Evaluation(fitness[0], shares=mine), eval_seconds[0])
        self.stepper.advance(step)
        self._stats.append([step.stats])
        if step.archive is not None:
            self._archives.append(step.archive)
        if not self.done:
            self.population = self.stepper.ask()[None]
        return time.perf_counter() - t0

    def checkpoints(self) -> list[Checkpoint]:
        """Each run's checkpoint now, as `stickles.evolve.Run` commits it."""
        if self.stepper is not None:
            return [self.stepper.checkpoint()]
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
            archives = tuple(self._archives)
            out.append(RunResult(run_id, stats, best[r], pops, cp, self.done, archives))
        self._stats, self._best, self._kept = [], [], []
        self._archives = []
        return out
