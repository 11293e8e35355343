"""Quality-diversity search through pyribs (`ribs`): MAP-Elites and CMA-ME.

Both keep a grid archive (`ribs.archives.GridArchive`) over two gait
descriptors, the contact shares of the `[qd]` table's `x` and `y` limb
groups (stickles.strategies.options.QD): every cell holds the stickle that
went furthest of those whose shares fall into it, so a run maps which gaits
exist and how far the best of each goes, where the other strategies find one
fastest gait. They need every stickle's shares (`descriptors = True`: the
run's engine is asked for them, `Job.descriptors`) and read them from the
Evaluation they are told.

Generation 0 is the paper's: `emitters x batch_size` random genomes drawn
from the run's generator as the GA draws them, added to the archive as they
score. From generation 1 on, a pyribs `Scheduler` asks each emitter for
`batch_size` stickles:

    map-elites  `GaussianEmitter`: elites drawn at random, every gene plus
                N(0, sigma) (Mouret and Clune 2015, arXiv:1504.04909)
    cma-me      `EvolutionStrategyEmitter`: CMA-ES with the "2imp" ranker
                (new cells first, then improvement) and a restart from a
                random elite when nothing improves (Fontaine et al. 2020,
                arXiv:1912.02400); emitter i starts at generation 0's
                i-th best, with step size sigma

A cell takes a stickle that falls into it if it is empty or the stickle went
further than its elite (MAP-Elites' rule, for both). The QD score is the sum
over the filled cells of the distance each elite went forward (max(d, 0): a
stickle that went backwards fills its cell but adds nothing), so it grows
with every cell filled and every elite improved. Genomes
are unbounded; a phase is wrapped into [0, 1) where a sample becomes a
genome, as for CMA-ES. Each pyribs object takes an integer seed, drawn from
the run's generator after generation 0's genomes.

The checkpoint is plain data: every value of the scheduler, its archive and
its emitters (their CMA-ES included) as arrays and numbers
(stickles.strategies.ribsstate), the samples to evaluate next and the seeds,
format 1 with the ribs version that wrote it; `restore` builds the scheduler
from the settings and seeds, sets those values, and checks that it gives the
stored population bit for bit. As for CMA-ES, CMA-ME's eigendecompositions
run on one BLAS thread and repeat bit for bit on one machine and its
installation.
"""

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

try:  # the `qd` extra: pip install stickles[qd]
    import ribs
    from ribs.archives import GridArchive
    from ribs.emitters import EvolutionStrategyEmitter, GaussianEmitter
    from ribs.schedulers import Scheduler
except ImportError:
    ribs = None  # type: ignore[assignment]

from ..engines.base import Evaluation
from ..errors import StickleError
from ..limbs import GROUPS
from ..ranges import MAX_INT
from ..results.elites import ArchiveStep, Elites
from ..results.records import Checkpoint
from .base import (
    array_json,
    checked_int,
    json_array,
    one_blas_thread,
    state_of,
    to_genomes,
)
from .ga import checked_fitness, random_genomes
from .ribsstate import from_plain, to_plain

FORMAT = 1


@dataclass(frozen=True)
class QDState:
    """population (n, n_dof, ns, 2): the genomes to evaluate; x (n, n_dof *
    ns * 2): the same samples unwrapped; seeds (1 + emitters,): the
    archive's and each emitter's; scheduler: None until generation 0 is
    told."""

    population: np.ndarray
    generation: int
    x: np.ndarray
    seeds: tuple[int, ...]
    scheduler: "Scheduler | None"


def checked_shares(shares, n: int) -> np.ndarray:
    """Contact shares (n, len(GROUPS)), each a finite number in [0, 1]."""
    if shares is None:
        raise StickleError("a quality-diversity strategy needs each stickle's shares")
    s = np.asarray(shares, dtype=np.float64)
    if s.shape != (n, len(GROUPS)):
        raise StickleError(
            f"shares must have shape ({n}, {len(GROUPS)}), got {s.shape}"
        )
    if not (np.isfinite(s).all() and (s >= 0).all() and (s <= 1).all()):
        raise StickleError("shares must be finite numbers in [0, 1]")
    return s


def settle(scheduler: "Scheduler") -> None:
    """Zero what pyribs's archive leaves uninitialised (np.empty): the fields
    of its empty cells and its list of filled cells past their count. It
    never reads them (an empty cell's values are defaults), so the run is
    unchanged, and its checkpoint is then a function of the run alone."""
    archive: Any = scheduler.archive
    store = archive._store  # pyribs's ArrayStore
    props = store._props
    props["occupied_list"][props["n_occupied"] :] = 0
    for values in store._fields.values():
        values[~props["occupied"]] = 0


def qd_score(distances: np.ndarray) -> float:
    """The QD score of an archive's elites' distances (k,): the sum of the
    distances forward, max(d, 0)."""
    return float(np.sum(np.maximum(distances, 0.0)))


class QDStrategy:
    """What MAP-Elites and CMA-ME share; a subclass makes the emitters."""

    name = ""
    descriptors = True  # told each stickle's contact shares (Job.descriptors)

    def __init__(self, setup):
        if ribs is None:
            raise StickleError(
                f"strategy {self.name!r} needs pyribs: pip install 'stickles[qd]'"
            )
        exp = setup.experiment
        self.options = exp.qd
        self.diversity = exp.ga.diversity
        self.n_dof, self.ns = setup.body.n_dof, exp.controller.ns
        self.dim = self.n_dof * self.ns * 2
        self.columns = [GROUPS.index(g) for g in self.options.descriptors]

    def emitters(
        self, archive: "GridArchive", x0s: np.ndarray, seeds: tuple[int, ...]
    ) -> list:
        """The emitters, emitter i from x0s[i] (dim,) with seeds[i]."""
        raise NotImplementedError

    def _scheduler(self, seeds: tuple[int, ...], x0s: np.ndarray) -> "Scheduler":
        o = self.options
        archive = GridArchive(
            solution_dim=self.dim,
            dims=(o.x_bins, o.y_bins),
            ranges=[(o.x_min, o.x_max), (o.y_min, o.y_max)],
            seed=seeds[0],
            extra_fields={
                "gen": ((), np.int64),
                "shares": ((len(GROUPS),), np.float64),
            },
        )
        return Scheduler(archive, self.emitters(archive, x0s, seeds[1:]))

    def _state(self, x: np.ndarray, generation: int, seeds, scheduler) -> QDState:
        pop = to_genomes(x, self.n_dof, self.ns)
        return QDState(pop, generation, x, tuple(seeds), scheduler)

    def init(self, seed: int) -> QDState:
        rng = np.random.default_rng(seed)
        n = self.options.population
        g = random_genomes(rng, n, self.n_dof, self.ns, self.diversity)
        drawn = rng.integers(MAX_INT, size=1 + self.options.emitters)
        seeds = tuple(int(s) for s in drawn)
        return self._state(g.reshape(n, -1), 0, seeds, None)

    def ask(self, state: QDState) -> np.ndarray:
        return state.population.copy()

    def tell(self, state: QDState, evaluation: Evaluation) -> QDState:
        """The next generation from each stickle's fitness and contact shares
        (`Evaluation.shares`, (population, len(GROUPS)))."""
        n = state.x.shape[0]
        f = checked_fitness(evaluation.fitness, n)
        s = checked_shares(evaluation.shares, n)
        fields = {"gen": np.full(n, state.generation), "shares": s}
        with one_blas_thread():
            if state.scheduler is None:
                order = np.argsort(-f, kind="stable")
                x0s = state.x[order[np.arange(self.options.emitters) % n]]
                scheduler = self._scheduler(state.seeds, x0s)
                scheduler.archive.add(state.x, f, s[:, self.columns], **fields)
            else:
                scheduler = copy.deepcopy(state.scheduler)
                scheduler.tell(f, s[:, self.columns], **fields)
            x = np.array(scheduler.ask(), dtype=np.float64)
        settle(scheduler)
        return self._state(x, state.generation + 1, state.seeds, scheduler)

    def elites(self, state: QDState) -> Elites:
        """The archive's elites, by cell (none before generation 0 is told)."""
        if state.scheduler is None:
            return Elites.empty(self.n_dof, self.ns, len(GROUPS))
        d = state.scheduler.archive.data()
        order = np.argsort(d["index"], kind="stable")
        return Elites(
            d["index"][order].astype(np.int64),
            d["gen"][order].astype(np.int64),
            d["objective"][order].astype(np.float64),
            d["shares"][order].astype(np.float64),
            to_genomes(d["solution"][order], self.n_dof, self.ns),
        )

    def archive_step(self, state: QDState) -> ArchiveStep:
        """What the generation told last (state.generation - 1) did to the
        archive: the elites it found, the cells and QD score after it."""
        e = self.elites(state)
        found = e.where(e.gens == state.generation - 1)
        score = qd_score(e.distances)
        return ArchiveStep(found, len(e), score)

    def checkpoint(self, state: QDState) -> Checkpoint:
        plain = None if state.scheduler is None else to_plain(state.scheduler)
        return Checkpoint(
            state.generation,
            state.population,
            {
                "strategy": self.name,
                "format": FORMAT,
                "ribs": ribs.__version__,
                "seeds": list(state.seeds),
                "x": array_json(state.x),
                "scheduler": plain,
            },
        )

    def restore(self, checkpoint: Checkpoint) -> QDState:
        d = state_of(checkpoint, self.name, FORMAT)
        seeds = d.get("seeds")
        if not isinstance(seeds, list) or len(seeds) != 1 + self.options.emitters:
            raise StickleError(
                f"its checkpoint's 'seeds' must be a list of "
                f"{1 + self.options.emitters} integers"
            )
        seeds = tuple(checked_int({"seed": s}, "seed", 0, MAX_INT) for s in seeds)
        x = json_array(d, "x", (self.options.population, self.dim))
        scheduler = None
        if checkpoint.next_gen > 0:
            x0s = np.zeros((self.options.emitters, self.dim))
            scheduler = self._scheduler(seeds, x0s)
            try:
                from_plain(scheduler, d.get("scheduler"))
            except StickleError as e:
                raise StickleError(
                    f"{e} (written with ribs {d.get('ribs')}, this is ribs "
                    f"{ribs.__version__})"
                ) from None
        state = self._state(x, checkpoint.next_gen, seeds, scheduler)
        got, want = (
            np.ascontiguousarray(a, "<f8")
            for a in (state.population, checkpoint.population)
        )
        if got.shape != want.shape or got.tobytes() != want.tobytes():
            raise StickleError(
                f"its {self.name} checkpoint's samples do not give its stored "
                "population: the checkpoint is damaged"
            )
        return state


class MapElitesStrategy(QDStrategy):
    name = "map-elites"

    def emitters(self, archive, x0s, seeds) -> list:
        o = self.options
        return [
            GaussianEmitter(
                archive, sigma=o.sigma, x0=x0, batch_size=o.batch_size, seed=s
            )
            for x0, s in zip(x0s, seeds, strict=True)
        ]


class CMAMEStrategy(QDStrategy):
    name = "cma-me"

    def emitters(self, archive, x0s, seeds) -> list:
        o = self.options
        return [
            EvolutionStrategyEmitter(
                archive,
                x0=x0,
                sigma0=o.sigma,
                ranker="2imp",
                selection_rule="filter",
                restart_rule="no_improvement",
                batch_size=o.batch_size,
                seed=s,
            )
            for x0, s in zip(x0s, seeds, strict=True)
        ]
