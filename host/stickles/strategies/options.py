"""The options of every strategy, as frozen dataclasses that an experiment
file's `[ga]`, `[cma_es]`, `[openai_es]` and `[qd]` tables build
(unknown keys and values out of range fail naming the key), and what a run
that an outside optimiser drove records of it (`[external]`).

Genome units: an amplitude is the sine's amplitude, a phase a fraction of the
period (docs/physics.md §2). The paper mutates every gene by uniform [-0.15,
0.15], a standard deviation of 0.15 / sqrt(3) = 0.0866; both evolution
strategies start from that spread, so that generation 1 of every strategy
perturbs a gene as much as the paper's mutation does.
"""

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .. import ranges
from ..limbs import GROUPS
from ..ranges import problems

PAPER_MUTATION_SD = 0.15 / math.sqrt(3.0)  # sd of the paper's uniform [-.15, .15]
PAPER_CHILDREN = 32  # the paper's 2 * 4^2 children a generation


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
        if self.elite > self.top_k:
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
        return problems(self, ranges.CMA_ES)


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
        return problems(self, ranges.OPENAI_ES)


@dataclass(frozen=True)
class QD:
    """Quality-diversity search (MAP-Elites, CMA-ME; stickles.strategies.qd):
    a grid over two gait descriptors, each a limb group's contact share (the
    share of frames in which the group touches the ground, 0..1), keeping in
    every cell the stickle that went furthest."""

    x: str = "knees"  # the grid's first descriptor: one of stickles.limbs.GROUPS
    y: str = "arms"  # the second (arms: hands or elbows touch)
    x_bins: int = 20  # cells along x: 20 over [0, 1] is 0.05 of share a cell,
    # so the knee crawl (knee share >= 5%) is every column but the first
    y_bins: int = 20  # cells along y
    x_min: float = 0.0  # the grid's range in each descriptor (a share outside
    x_max: float = 1.0  # it falls into the nearest edge cell)
    y_min: float = 0.0
    y_max: float = 1.0
    emitters: int = 4  # pyribs's CMA-ME papers run 5-15 on larger budgets;
    # 4 x 8 keeps the paper's 32 stickles a generation
    batch_size: int = 8  # stickles each emitter asks for a generation
    sigma: float = PAPER_MUTATION_SD  # MAP-Elites' Gaussian mutation, CMA-ME's
    # initial step size: the paper's mutation spread, as the other strategies

    def check(self) -> list[tuple[str, str]]:
        out = []
        for key in ("x", "y"):
            if getattr(self, key) not in GROUPS:
                out.append(
                    (
                        key,
                        f"must be one of {', '.join(GROUPS)}, "
                        f"got {getattr(self, key)!r}",
                    )
                )
        if not out and self.x == self.y:
            out.append(("y", f"must differ from x ({self.x!r})"))
        for axis in ("x", "y"):
            low, high = getattr(self, f"{axis}_min"), getattr(self, f"{axis}_max")
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                out.append(
                    (
                        f"{axis}_max",
                        f"must be finite and > {axis}_min ({low}), got {high}",
                    )
                )
        return out + problems(self, ranges.QD)

    @property
    def descriptors(self) -> tuple[str, str]:
        """The grid's two groups, (x, y)."""
        return (self.x, self.y)

    @property
    def population(self) -> int:
        """Stickles a generation: emitters x batch_size."""
        return self.emitters * self.batch_size

    @property
    def cells(self) -> int:
        """Cells of the grid: x_bins x y_bins."""
        return self.x_bins * self.y_bins

    def bin_of(self, axis: str, share: float) -> int:
        """The bin (0 .. bins - 1) of a share along `axis` ("x" or "y"), as
        pyribs's grid places it (its epsilon 1e-6 included; a value outside
        the range: the edge bin)."""
        low, high = getattr(self, f"{axis}_min"), getattr(self, f"{axis}_max")
        bins = getattr(self, f"{axis}_bins")
        i = int((bins * (share - low) + 1e-6) / (high - low))
        return min(max(i, 0), bins - 1)

    def grid_index(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ix, iy) of flat cell indices (pyribs's: ix * y_bins + iy)."""
        return np.divmod(np.asarray(cells, dtype=np.int64), self.y_bins)

    def centres(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The descriptor values (x, y) at the centres of flat cells."""
        ix, iy = self.grid_index(cells)
        wx = (self.x_max - self.x_min) / self.x_bins
        wy = (self.y_max - self.y_min) / self.y_bins
        return self.x_min + (ix + 0.5) * wx, self.y_min + (iy + 0.5) * wy


@dataclass(frozen=True)
class External:
    """An outside optimiser's run (strategy "external", stored by
    stickles.Recorder): the optimiser's name and settings as its script gave
    them (JSON-able), and the stickles of its largest generation. stickles
    reads such a run as its own strategies' and never runs or resumes it."""

    optimiser: str = "external"
    population: int = 1
    settings: dict[str, Any] = field(default_factory=dict)

    def check(self) -> list[tuple[str, str]]:
        if self.population < 1:
            return [("population", f"must be >= 1, got {self.population}")]
        if not self.optimiser.strip():
            return [("optimiser", "must name the optimiser, got an empty name")]
        return []
