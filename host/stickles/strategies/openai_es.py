"""OpenAI-ES (Salimans et al. 2017, arXiv:1703.03864) in numpy.

Each generation samples population / 2 directions eps ~ N(0, I) and
evaluates the antithetic pairs mean + sigma eps (the first half of the
population) and mean - sigma eps (the second half). The scores are shaped
into centred ranks (rank / (n - 1) - 0.5, ties to the lower index), the
gradient estimate is g = sum_i (r+_i - r-_i) eps_i / n, as in the paper's
code, and the mean climbs it by an Adam step (or SGD with momentum). The mean
starts at one genome drawn as the paper's generation 0 draws them.
"""

from dataclasses import dataclass

import numpy as np

from ..engines.base import Evaluation
from ..results.records import Checkpoint
from .base import (
    array_json,
    checked_int,
    generator_state,
    json_array,
    state_of,
    to_genomes,
)
from .ga import checked_fitness, generator, random_genomes

FORMAT = 1
BETA1, BETA2, EPSILON = 0.9, 0.999, 1e-8  # Adam: Kingma and Ba 2015
MOMENTUM = 0.9  # SGD: as Salimans et al.'s code


@dataclass(frozen=True)
class ESState:
    """mean, m, v: (d,) with d = n_dof * ns * 2 (m, v: the optimizer's
    moments; SGD uses m only); step: optimizer steps taken; eps (population
    / 2, d): the directions of `population` (population, n_dof, ns, 2)."""

    population: np.ndarray
    generation: int
    mean: np.ndarray
    m: np.ndarray
    v: np.ndarray
    step: int
    eps: np.ndarray
    rng: np.random.Generator


def centred_ranks(f: np.ndarray) -> np.ndarray:
    """Ranks of f (n,) scaled to [-0.5, 0.5]; equal scores: lower index lower."""
    ranks = np.empty(f.size)
    ranks[np.argsort(f, kind="stable")] = np.arange(f.size)
    return ranks / (f.size - 1) - 0.5


class OpenAIESStrategy:
    name = "openai-es"

    def __init__(self, setup):
        exp = setup.experiment
        self.options = exp.openai_es
        self.diversity = exp.ga.diversity
        self.n_dof, self.ns = setup.body.n_dof, exp.controller.ns

    def _sample(self, mean, m, v, step, rng, generation) -> ESState:
        eps = rng.standard_normal((self.options.population // 2, mean.size))
        x = np.concatenate(
            [mean + self.options.sigma * eps, mean - self.options.sigma * eps]
        )
        pop = to_genomes(x, self.n_dof, self.ns)
        return ESState(pop, generation, mean, m, v, step, eps, rng)

    def init(self, seed: int) -> ESState:
        rng = np.random.default_rng(seed)
        mean = random_genomes(rng, 1, self.n_dof, self.ns, self.diversity).ravel()
        zero = np.zeros_like(mean)
        return self._sample(mean, zero, zero, 0, rng, 0)

    def ask(self, state: ESState) -> np.ndarray:
        return state.population.copy()

    def tell(self, state: ESState, evaluation: Evaluation) -> ESState:
        s, o = state, self.options
        r = centred_ranks(checked_fitness(evaluation.fitness, s.population.shape[0]))
        half = s.eps.shape[0]
        w = (r[:half] - r[half:])[:, None]
        g = np.sum(w * s.eps, axis=0) / r.size  # row by row: no BLAS, same bits
        step = s.step + 1
        if o.optimizer == "adam":
            m = BETA1 * s.m + (1 - BETA1) * g
            v = BETA2 * s.v + (1 - BETA2) * g * g
            a = o.learning_rate * np.sqrt(1 - BETA2**step) / (1 - BETA1**step)
            mean = s.mean + a * m / (np.sqrt(v) + EPSILON)
        else:
            m, v = MOMENTUM * s.m + (1 - MOMENTUM) * g, s.v
            mean = s.mean + o.learning_rate * m
        rng = generator(generator_state(s.rng))  # a copy: `state` stays as it is
        return self._sample(mean, m, v, step, rng, s.generation + 1)

    def checkpoint(self, state: ESState) -> Checkpoint:
        s = state
        return Checkpoint(
            s.generation,
            s.population,
            {
                "strategy": self.name,
                "format": FORMAT,
                "rng": generator_state(s.rng),
                "step": s.step,
                **{k: array_json(getattr(s, k)) for k in ("mean", "m", "v", "eps")},
            },
        )

    def restore(self, checkpoint: Checkpoint) -> ESState:
        d = state_of(checkpoint, self.name, FORMAT)
        size = self.n_dof * self.ns * 2
        shapes = {
            "mean": (size,),
            "m": (size,),
            "v": (size,),
            "eps": (self.options.population // 2, size),
        }
        arrays = {k: json_array(d, k, shape) for k, shape in shapes.items()}
        return ESState(
            checkpoint.population,
            checkpoint.next_gen,
            step=checked_int(d, "step", 0, 2**62),
            rng=generator(d.get("rng")),
            **arrays,
        )
