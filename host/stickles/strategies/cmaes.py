"""CMA-ES through Hansen's `cma` package (pip name `cma`), ask/tell.

The mean starts at one genome drawn from the run's generator as the paper's
generation 0 draws them; the step size and population come from the
experiment's `[cma_es]` table (stickles.strategies.options). `cma` draws its
normal samples with the `randn` option, here the run's numpy Generator, so
the run is a function of its seed only (cma's own `seed`, which would seed
numpy's global generator, is off). `cma` minimises: it is told -fitness.

The state holds the `CMAEvolutionStrategy` object (its generator inside), the
unwrapped samples of the population to evaluate, the run's seed and every
fitness it has been told; `tell` works on a copy. The checkpoint is plain
data: the seed and that fitness history (format 2, with the `cma` version
that wrote it), and `restore` rebuilds the object by replaying the history
through ask/tell from the seed, then checks that the replay gives the
stored population bit for bit. Nothing is unpickled: a format 1 checkpoint
(a pickle, from an older stickles) is refused with the way to rebuild it
from the run's stored scores (`legacy_fitness_rows`).

`cma` decomposes its covariance matrix (n x n, n = n_dof * ns * 2) with
numpy's LAPACK each generation; that runs on one BLAS thread here (a
threaded BLAS beside the OpenCL device's threads made it a hundred times
slower). The decomposition's last bits may depend on the BLAS build and the
CPU's kernels, so a CMA-ES run repeats bit for bit on one machine and its
installation; the other strategies' arithmetic is elementwise.
"""

import copy
from dataclasses import dataclass

import cma
import numpy as np

from ..engines.base import Evaluation
from ..errors import StickleError
from ..results.records import Checkpoint
from .base import (
    array_json,
    checked_int,
    json_array,
    one_blas_thread,
    pickled_checkpoint,
    state_of,
    to_genomes,
)
from .ga import checked_fitness, random_genomes

FORMAT = 2


class NormalDraws:
    """cma's `randn(lam, n)`: standard normal (lam, n) from a Generator."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, lam: int, n: int) -> np.ndarray:
        return self.rng.standard_normal((lam, n))


@dataclass(frozen=True)
class CMAState:
    """population (lambda, n_dof, ns, 2): the genomes to evaluate; x (lambda,
    n_dof * ns * 2): the same samples unwrapped, as `cma` gave them; told
    (generation, lambda): the fitness of every generation before, as told."""

    population: np.ndarray
    generation: int
    es: cma.CMAEvolutionStrategy
    x: np.ndarray
    seed: int
    told: np.ndarray


class CMAStrategy:
    name = "cma-es"

    def __init__(self, setup):
        exp = setup.experiment
        self.options = exp.cma_es
        self.diversity = exp.ga.diversity
        self.n_dof, self.ns = setup.body.n_dof, exp.controller.ns

    def _sample(
        self, es: cma.CMAEvolutionStrategy, seed: int, told: np.ndarray
    ) -> CMAState:
        x = np.array(es.ask(), dtype=np.float64)
        pop = to_genomes(x, self.n_dof, self.ns)
        return CMAState(pop, told.shape[0], es, x, seed, told)

    def init(self, seed: int) -> CMAState:
        rng = np.random.default_rng(seed)
        x0 = random_genomes(rng, 1, self.n_dof, self.ns, self.diversity).ravel()
        opts = {
            "popsize": self.options.population,
            "randn": NormalDraws(rng),
            "seed": float("nan"),  # no global seeding: `randn` draws
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        with one_blas_thread():
            es = cma.CMAEvolutionStrategy(x0, self.options.sigma0, opts)
            return self._sample(es, seed, np.zeros((0, self.options.population)))

    def ask(self, state: CMAState) -> np.ndarray:
        return state.population.copy()

    def tell(self, state: CMAState, evaluation: Evaluation) -> CMAState:
        f = checked_fitness(evaluation.fitness, state.x.shape[0])
        es = copy.deepcopy(state.es)
        told = np.concatenate([state.told, f[None]])
        with one_blas_thread():
            es.tell(list(state.x), list(-f))
            return self._sample(es, state.seed, told)

    def checkpoint(self, state: CMAState) -> Checkpoint:
        return Checkpoint(
            state.generation,
            state.population,
            {
                "strategy": self.name,
                "format": FORMAT,
                "cma": cma.__version__,
                "seed": state.seed,
                "told": array_json(state.told),
            },
        )

    def restore(self, checkpoint: Checkpoint) -> CMAState:
        if pickled_checkpoint(checkpoint):
            raise StickleError(
                "its CMA-ES checkpoint is a Python pickle (written by an older "
                "stickles), and loading a pickle can run any code, so it is not "
                "loaded (`replay` rebuilds the state from the run's scores)"
            )
        d = state_of(checkpoint, self.name, FORMAT)
        seed = checked_int(d, "seed", 0, 2**64 - 1)
        lam = self.options.population
        told = json_array(d, "told", (checkpoint.next_gen, lam))
        return self.replay(seed, told, checkpoint.population, d.get("cma"))

    def replay(
        self, seed: int, told: np.ndarray, population: np.ndarray, version=None
    ) -> CMAState:
        """The state after telling `told` (generations, lambda) from `seed`,
        checked to give `population` (lambda, n_dof, ns, 2) as the run did."""
        if not np.isfinite(told).all():
            raise StickleError("its CMA-ES checkpoint holds a non-finite fitness")
        state = self.init(seed)
        for f in told:
            state = self.tell(state, Evaluation(f))
        got, want = (
            np.ascontiguousarray(a, "<f8") for a in (state.population, population)
        )
        if got.shape != want.shape or got.tobytes() != want.tobytes():
            made = f"cma {version}" if version else "another installation"
            raise StickleError(
                f"replaying its {told.shape[0]} generations of CMA-ES does not "
                f"give the stored population (written with {made}, this is "
                f"cma {cma.__version__}): the checkpoint is damaged or from "
                "another installation"
            )
        return state
