"""CMA-ES through Hansen's `cma` package (pip name `cma`), ask/tell.

The mean starts at one genome drawn from the run's generator as the paper's
generation 0 draws them; the step size and population come from the
experiment's `[cma_es]` table (stickles.strategies.options). `cma` draws its
normal samples with the `randn` option, here the run's numpy Generator, so
the run is a function of its seed only (cma's own `seed`, which would seed
numpy's global generator, is off). `cma` minimises: it is told -fitness.

The state holds the `CMAEvolutionStrategy` object (its generator inside) and
the unwrapped samples of the population to evaluate; `tell` works on a copy.
The checkpoint pickles both (base64 in the JSON part, with the `cma` version
that wrote it); a run database is then as trusted as any pickle.

`cma` decomposes its covariance matrix (n x n, n = n_dof * ns * 2) with
numpy's LAPACK each generation; that runs on one BLAS thread here (a
threaded BLAS beside the OpenCL device's threads made it a hundred times
slower). The decomposition's last bits may depend on the BLAS build and the
CPU's kernels, so a CMA-ES run repeats bit for bit on one machine and its
installation; the other strategies' arithmetic is elementwise.
"""

import base64
import pickle
from dataclasses import dataclass

import cma
import numpy as np
from threadpoolctl import ThreadpoolController

from ..store import Checkpoint
from .base import state_of, to_genomes
from .ga import checked_fitness, random_genomes

FORMAT = 1
_THREADS: list[ThreadpoolController] = []  # one, made at the first use


def one_blas_thread():
    """A context in which BLAS and LAPACK calls run on one thread."""
    if not _THREADS:
        _THREADS.append(ThreadpoolController())
    return _THREADS[0].limit(limits=1, user_api="blas")


class NormalDraws:
    """cma's `randn(lam, n)`: standard normal (lam, n) from a Generator."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, lam: int, n: int) -> np.ndarray:
        return self.rng.standard_normal((lam, n))


@dataclass(frozen=True)
class CMAState:
    """population (lambda, n_dof, ns, 2): the genomes to evaluate; x (lambda,
    n_dof * ns * 2): the same samples unwrapped, as `cma` gave them."""

    population: np.ndarray
    generation: int
    es: cma.CMAEvolutionStrategy
    x: np.ndarray


class CMAStrategy:
    name = "cma-es"

    def __init__(self, setup):
        exp = setup.experiment
        self.options = exp.cma_es
        self.diversity = exp.ga.diversity
        self.n_dof, self.ns = setup.body.n_dof, exp.controller.ns

    def _sample(self, es: cma.CMAEvolutionStrategy, generation: int) -> CMAState:
        x = np.array(es.ask(), dtype=np.float64)
        return CMAState(to_genomes(x, self.n_dof, self.ns), generation, es, x)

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
            return self._sample(es, 0)

    def ask(self, state: CMAState) -> np.ndarray:
        return state.population.copy()

    def tell(self, state: CMAState, fitness: np.ndarray) -> CMAState:
        f = checked_fitness(fitness, state.x.shape[0])
        es = pickle.loads(pickle.dumps(state.es))
        with one_blas_thread():
            es.tell(list(state.x), list(-f))
            return self._sample(es, state.generation + 1)

    def checkpoint(self, state: CMAState) -> Checkpoint:
        blob = pickle.dumps((state.es, state.x))
        return Checkpoint(
            state.generation,
            state.population,
            {
                "strategy": self.name,
                "format": FORMAT,
                "cma": cma.__version__,
                "pickle": base64.b64encode(blob).decode(),
            },
        )

    def restore(self, checkpoint: Checkpoint) -> CMAState:
        d = state_of(checkpoint, self.name, FORMAT)
        es, x = pickle.loads(base64.b64decode(d["pickle"]))
        return CMAState(checkpoint.population, checkpoint.next_gen, es, x)
