"""The options of every strategy, as frozen dataclasses that an experiment
file's `[ga]`, `[cma_es]` and `[openai_es]` tables build
(unknown keys and values out of range fail naming the key).

Genome units: an amplitude is the sine's amplitude, a phase a fraction of the
period (docs/physics.md §2). The paper mutates every gene by uniform [-0.15,
0.15], a standard deviation of 0.15 / sqrt(3) = 0.0866; both evolution
strategies start from that spread, so that generation 1 of every strategy
perturbs a gene as much as the paper's mutation does.
"""

import math
from dataclasses import dataclass
from typing import Literal

from .. import ranges
from ..ranges import problems

PAPER_MUTATION_SD = 0.15 / math.sqrt(3.0)  # sd of the paper's uniform [-.15, .15]
PAPER_CHILDREN = 32  # the paper's 2 * 4^2 children a generation


def _positive(obj, keys: tuple[str, ...]) -> list[tuple[str, str]]:
    out = []
    for key in keys:
        value = getattr(obj, key)
        if not 0 < value < float("inf"):
            out.append((key, f"must be a finite number > 0, got {value}"))
    return out


@dataclass(frozen=True)
class GA:
    """The paper's genetic algorithm: breed the best, mutate every child."""

    initial_population: int = 64  # paper: "64 initial beings"
    top_k: int = 4  # paper: "The top four scorers are selected"
    mutation: float = 0.15  # paper: "mutation rate .15"
    diversity: float = 0.15  # paper: "initial diversity .15"
    elite: int = 0  # paper: none; the best `elite` parents survive unmutated

    def check(self) -> list[tuple[str, str]]:
        out = problems(self, ranges.GA)
        if out:
            return out
        if self.top_k > self.initial_population:
            out.append(
                (
                    "top_k",
                    f"must be <= initial_population "
                    f"({self.initial_population}), got {self.top_k}",
                )
            )
        if self.elite < 0:
            out.append(("elite", f"must be >= 0, got {self.elite}"))
        elif self.elite > self.top_k:
            out.append(("elite", f"must be <= top_k ({self.top_k}), got {self.elite}"))
        return out

    @property
    def children(self) -> int:
        """Population size after generation 0: 2 * top_k**2 children + elite."""
        return 2 * self.top_k * self.top_k + self.elite


@dataclass(frozen=True)
class CMAES:
    """CMA-ES (Hansen's `cma` package) on the flattened genome.

    The mean starts at one genome drawn as the paper's generation 0 draws them
    (amplitudes uniform in [-ga.diversity, ga.diversity], phases uniform in
    [0, 1)). No bounds: the paper's mutation bounds neither amplitudes nor
    phases, so the search is unbounded and a phase is wrapped into [0, 1) where
    a sample becomes a genome (the controller is periodic in it).
    """

    population: int = PAPER_CHILDREN  # lambda; cma's own default would be
    # 4 + 3 ln(n) = 16 or 18 for the stickle's 72 or 108 genes
    sigma0: float = PAPER_MUTATION_SD  # cma's docs: the optimum should lie in
    # x0 +- 3 sigma0; 3 x 0.0866 = 0.26 is a quarter of the phase's period

    def check(self) -> list[tuple[str, str]]:
        out = []
        if self.population < 2:
            out.append(("population", f"must be >= 2, got {self.population}"))
        return out + _positive(self, ("sigma0",))


@dataclass(frozen=True)
class OpenAIES:
    """OpenAI-ES (Salimans et al. 2017, arXiv:1703.03864): antithetic Gaussian
    perturbations of one mean, centred-rank fitness shaping, an Adam (or SGD
    with momentum) step; the mean starts as CMA-ES's does."""

    population: int = PAPER_CHILDREN  # stickles a generation: population / 2
    # antithetic pairs (mean + sigma eps, mean - sigma eps)
    sigma: float = PAPER_MUTATION_SD  # the paper's mutation spread (module doc);
    # Salimans et al. used 0.02 on network weights
    learning_rate: float = 0.5 * PAPER_MUTATION_SD  # Salimans et al.'s MuJoCo
    # runs: Adam step 0.01 with sigma 0.02, the step half of sigma; kept so
    optimizer: Literal["adam", "sgd"] = "adam"  # Adam: beta1 0.9, beta2 0.999,
    # eps 1e-8 (Kingma and Ba 2015, as Salimans et al.'s code); SGD: momentum 0.9

    def check(self) -> list[tuple[str, str]]:
        out = []
        if self.population < 2 or self.population % 2:
            out.append(
                ("population", f"must be even and >= 2, got {self.population}")
            )
        return out + _positive(self, ("sigma", "learning_rate"))
