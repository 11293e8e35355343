"""The rows of a results file as Python values, importable without SQLite
(the strategies, the flocks and the readers share them).

`RunInfo` is a row of `runs`, `GenerationStats` one of `generations`,
`Checkpoint` what resumes a run (population (n, n_dof, ns, 2) and the
strategy's state), and `StoredRun` a run read back with its generations'
columns (G, 7) under their names.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class RunInfo:
    """One row of `runs`; config is the resolved configuration's JSON text."""

    run_id: str
    sweep_id: str | None
    name: str
    config: str
    seed: int
    status: str
    created: str
    updated: str
    host: str
    engine: str
    precision: str
    kernel_seconds: float
    host_seconds: float


@dataclass(frozen=True)
class GenerationStats:
    """One row of `generations`: the scores of generation `gen` summarised."""

    gen: int
    best: float
    mean: float
    median: float
    worst: float
    best_index: int
    eval_seconds: float
    host_seconds: float

    @classmethod
    def of(
        cls, gen: int, fitness: np.ndarray, eval_seconds: float, host_seconds: float
    ) -> "GenerationStats":
        """Statistics of fitness (population,); best_index: first maximum."""
        f = np.asarray(fitness, dtype=np.float64)
        return cls.many(gen, f[None], [eval_seconds], [host_seconds])[0]

    @classmethod
    def many(
        cls,
        gen: int,
        fitness: np.ndarray,
        eval_seconds: Sequence[float],
        host_seconds: Sequence[float],
    ) -> list["GenerationStats"]:
        """`of` of every row of fitness (runs, population), each reduced over
        its own row as `of` reduces a lone population."""
        f = np.asarray(fitness, dtype=np.float64)
        s = np.sort(f, axis=1)  # the median as np.median gives it, without its
        n = f.shape[1]  # overhead
        median = (s[:, (n - 1) // 2] + s[:, n // 2]) / 2.0
        columns = zip(
            f.max(axis=1).tolist(),
            f.mean(axis=1).tolist(),
            median.tolist(),
            f.min(axis=1).tolist(),
            np.argmax(f, axis=1).tolist(),
            eval_seconds,
            host_seconds,
            strict=True,
        )
        return [
            cls(gen, best, mean, med, worst, index, float(e), float(h))
            for best, mean, med, worst, index, e, h in columns
        ]


# the columns of `generations` after the generation number, in order
GENERATION_COLUMNS = tuple(GenerationStats.__dataclass_fields__)[1:]

# a logger's hook, called with (run id, generation, its statistics) once a
# generation is in the store (stickles.evolve, stickles.sweep.driver)
OnGeneration = Callable[[str, int, GenerationStats], None]


@dataclass(frozen=True)
class Checkpoint:
    """What resumes a run: the population (n, n_dof, ns, 2) of `next_gen`, not
    yet evaluated, and the strategy's state (a JSON-able dict) after breeding
    it: the paper GA's generator state, or another strategy's self-describing
    object (stickles.strategies.base). An outside optimiser's run
    (stickles.problem.Recorder): the genomes of the generation `next_gen`
    follows, and the state its optimiser handed over with it."""

    next_gen: int
    population: np.ndarray
    strategy_state: dict


@dataclass(frozen=True)
class StoredRun:
    """A run as its results file holds it: its row, its cell ({} outside a
    sweep) and its generations' columns (G, 7), GENERATION_COLUMNS in order,
    one row per generation written."""

    info: RunInfo
    cell: dict[str, Any]
    columns: np.ndarray

    @classmethod
    def of(
        cls, info: RunInfo, cell: dict[str, Any], table: dict[str, np.ndarray]
    ) -> "StoredRun":
        """The run `info` with its columns from `table` (by run id, as
        stickles.results.store.Store.generation_table gives them)."""
        empty = np.empty((0, len(GENERATION_COLUMNS)))
        return cls(info, cell, table.get(info.run_id, empty))

    @property
    def run_id(self) -> str:
        return self.info.run_id

    @property
    def seed(self) -> int:
        return self.info.seed

    @property
    def generations(self) -> int:
        """How many generations the run has written."""
        return len(self.columns)

    @property
    def best(self) -> np.ndarray:
        """(G,) each generation's best score."""
        return self.columns[:, 0]

    @property
    def mean(self) -> np.ndarray:
        return self.columns[:, 1]

    @property
    def median(self) -> np.ndarray:
        return self.columns[:, 2]

    @property
    def worst(self) -> np.ndarray:
        return self.columns[:, 3]

    @property
    def best_index(self) -> np.ndarray:
        """(G,) the index of each generation's best stickle (as float64)."""
        return self.columns[:, 4]

    @property
    def eval_seconds(self) -> np.ndarray:
        return self.columns[:, 5]

    @property
    def host_seconds(self) -> np.ndarray:
        return self.columns[:, 6]
