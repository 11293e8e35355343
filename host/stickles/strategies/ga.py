"""The paper's genetic algorithm as an ask/tell strategy with explicit state.

    ga = PaperGA(params, body, ns)
    state = ga.init(seed)
    while ...:
        genomes = ga.ask(state)            # (population, n_dof, ns, 2)
        state = ga.tell(state, fitness)    # fitness: (population,)

Generation 0 is random; every later generation is bred from the `top_k` best of
the previous one (every ordered pair gives a left-bred and a leg-bred child),
then every child is mutated. All randomness comes from the state's
`numpy.random.Generator`, so a state saved with `state_dict()` resumes exactly.

`tell_many` is `tell` of many runs at once, their populations stacked
(runs, population, n_dof, ns, 2): selection, both crossovers and mutation as
whole-array operations, each run drawing from its own generator exactly the
numbers a lone `tell` draws, so the children are the same, bit for bit.
"""

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..body import Body
from ..errors import StickleError
from ..rows import over_rows
from .options import GA

LEFT_FROM_A = ("head", "left_arm", "left_leg")  # left-bred: the rest from B
LEGS_FROM_B = ("left_leg", "right_leg")  # leg-bred: the rest from A


def random_genomes(
    rng: np.random.Generator, n: int, n_dof: int, ns: int, diversity: float
) -> np.ndarray:
    """Generation 0: (n, n_dof, ns, 2); amplitudes uniform in [-d, d], then
    phases uniform in [0, 1), each drawn as one array."""
    g = np.empty((n, n_dof, ns, 2))
    g[..., 0] = rng.uniform(-diversity, diversity, size=(n, n_dof, ns))
    g[..., 1] = rng.uniform(0.0, 1.0, size=(n, n_dof, ns))
    return g


def select(fitness: np.ndarray, k: int) -> np.ndarray:
    """Indices (k,) of the k best, best first; ties go to the lower index."""
    return select_many(np.asarray(fitness)[None], k)[0]


def select_many(fitness: np.ndarray, k: int) -> np.ndarray:
    """`select` of every row: fitness (runs, n) -> indices (runs, k)."""
    return np.argsort(-np.asarray(fitness), axis=1, kind="stable")[:, :k]


def child_sources(k: int, body: Body) -> np.ndarray:
    """The parent (a rank in 0..k-1) of every child's every DOF, (2 k^2, n_dof).

    For A in ranks, for B in ranks (A = B included): the left-bred child
    (head, left arm, left leg from A; right arm, right leg from B), then the
    leg-bred child (head and both arms from A; both legs from B).
    """
    pair = np.arange(2 * k * k) // 2  # children 2i, 2i+1 come from pair i
    a, b = pair // k, pair % k  # A and B of each ordered pair (A, B)
    from_a = np.where(
        (np.arange(2 * k * k) % 2 == 0)[:, None],
        body.group_mask(LEFT_FROM_A),
        ~body.group_mask(LEGS_FROM_B),
    )
    return np.where(from_a, a[:, None], b[:, None])


def breed(parents: np.ndarray, body: Body) -> np.ndarray:
    """Children (2 k^2, n_dof, ns, 2) of parents (k, n_dof, ns, 2) in rank
    order (see `child_sources`)."""
    src = child_sources(parents.shape[0], body)
    return parents[src, np.arange(body.n_dof)]


def breed_many(
    populations: np.ndarray, ranked: np.ndarray, sources: np.ndarray
) -> np.ndarray:
    """`breed` of every run in one gather: populations (runs, n, n_dof, ns, 2),
    ranked (runs, k) parent indices best first, sources (2 k^2, n_dof) from
    `child_sources` -> children (runs, 2 k^2, n_dof, ns, 2), a new array."""
    runs, n, n_dof = populations.shape[:3]
    parent = ranked[:, sources] + (n * np.arange(runs))[:, None, None]
    genes = populations.reshape(runs * n * n_dof, -1)  # one row a DOF
    rows = parent * n_dof + np.arange(n_dof)  # (runs, children, n_dof)
    return genes.take(rows.ravel(), axis=0).reshape(
        (runs, sources.shape[0]) + populations.shape[2:]
    )


def mutate(genomes: np.ndarray, rng: np.random.Generator, m: float) -> np.ndarray:
    """A copy (..., 2) with every amplitude and phase moved by uniform [-m, m]
    (one draw over the whole array); phases wrap into [0, 1)."""
    out = np.array(genomes, dtype=np.float64)[None]
    mutate_many(out, (rng,), m)
    return out[0]


def mutate_many(
    genomes: np.ndarray, rngs: Sequence[np.random.Generator], m: float
) -> None:
    """`mutate` of every run in place: genomes (runs, ..., 2) float64, C order;
    run r draws from rngs[r].

    Each run's draw is `rngs[r].uniform(-m, m, size=genomes[r].shape)`, bit
    for bit: numpy computes that as low + (high - low) * u of the same
    `random()` doubles u, here filled in place and scaled a block of runs at
    a time (`stickles.rows`); phases wrap with `wrap_phases`.
    """
    if len(rngs) != genomes.shape[0]:
        raise ValueError(f"{len(rngs)} generators for {genomes.shape[0]} runs")
    low = -m
    span = m - low

    def block(lo: int, hi: int) -> None:
        g = genomes[lo:hi]
        noise = np.empty_like(g)
        for row, rng in zip(noise, rngs[lo:hi], strict=True):
            rng.random(out=row)
        noise *= span
        noise += low
        g += noise
        wrap_phases(g[..., 1])

    over_rows(block, genomes.shape[0], genomes[0].nbytes)


def checked_fitness(fitness: np.ndarray, n: int) -> np.ndarray:
    """fitness as float64 (n,), refusing another shape, NaN or infinity."""
    f = np.asarray(fitness, dtype=np.float64)
    if f.shape != (n,):
        raise StickleError(
            f"fitness must have shape ({n},) for this population, got {f.shape}"
        )
    if not np.isfinite(f).all():
        raise StickleError("fitness contains NaN or infinity")
    return f


BIT_GENERATORS = {
    cls.__name__: cls
    for cls in (
        np.random.PCG64,
        np.random.PCG64DXSM,
        np.random.MT19937,
        np.random.Philox,
        np.random.SFC64,
    )
}


def generator(state: Any) -> np.random.Generator:
    """A generator in a state that `rng.bit_generator.state` gave (read from
    a file: a known bit generator only, a damaged state a StickleError)."""
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if name not in BIT_GENERATORS:
        raise StickleError(
            f"the generator state names bit generator {name!r}, not one of "
            f"{', '.join(BIT_GENERATORS)}"
        )
    bit_generator: Any = BIT_GENERATORS[name]()
    try:
        bit_generator.state = state
    except (TypeError, ValueError, KeyError, OverflowError) as e:
        raise StickleError(f"the generator state is damaged ({e})") from None
    return np.random.Generator(bit_generator)


def wrap_phases(phase: np.ndarray) -> None:
    """Phases (any shape, float64, finite) into [0, 1) in place, as
    np.where(np.mod(x, 1) < 1, np.mod(x, 1), 0): x - floor(x) is np.mod(x, 1.0)
    for every finite x (exact for x >= 0; for x < 0 both round the exact
    x - trunc(x) + 1 once), and both may round up to 1, which becomes 0."""
    phase -= np.floor(phase)
    phase[phase >= 1.0] = 0.0


@dataclass(frozen=True)
class GAState:
    """Everything the strategy needs: the population to evaluate next
    (population, n_dof, ns, 2), its generation number and the generator."""

    population: np.ndarray
    generation: int
    rng: np.random.Generator

    def state_dict(self) -> dict:
        """{"population": array, "generation": int, "rng": JSON-able dict}."""
        return {
            "population": self.population.copy(),
            "generation": self.generation,
            "rng": json.loads(json.dumps(self.rng.bit_generator.state)),
        }

    @classmethod
    def from_state(cls, d: dict) -> "GAState":
        """The inverse of `state_dict`: the same future, bit for bit."""
        return cls(
            np.array(d["population"], dtype=np.float64),
            int(d["generation"]),
            generator(d["rng"]),
        )


class PaperGA:
    """The paper's GA for one body and controller size (see the module doc).

    Args:
        params: The GA's numbers (population, top_k, mutation, diversity, elite).
        body: The body whose DOFs the genomes drive.
        ns: Sines per joint (NS).
    """

    def __init__(self, params: GA, body: Body, ns: int):
        self.params = params
        self.body = body
        self.ns = ns
        self.sources = child_sources(params.top_k, body)  # (children, n_dof)

    def init(self, seed: int) -> GAState:
        """Generation 0 drawn from `np.random.default_rng(seed)`.

        Args:
            seed: The run's seed.
        """
        rng = np.random.default_rng(seed)
        p = self.params
        pop = random_genomes(
            rng, p.initial_population, self.body.n_dof, self.ns, p.diversity
        )
        return GAState(pop, 0, rng)

    def ask(self, state: GAState) -> np.ndarray:
        """The genomes to evaluate (population, n_dof, ns, 2) (a copy).

        Args:
            state: The GA's state.
        """
        return state.population.copy()

    def tell(self, state: GAState, fitness: np.ndarray) -> GAState:
        """The next generation from the scores (population,) of `ask`'s genomes.

        Children: 2 top_k^2 mutated children, then the best `elite` parents
        unmutated. The given state is not changed except for its generator,
        which the new state shares.

        Args:
            state: The state `ask` was given.
            fitness: The scores (population,) of `ask`'s genomes.
        """
        f = checked_fitness(fitness, state.population.shape[0])
        nxt = self.tell_many(state.population[None], f[None], (state.rng,))
        return GAState(nxt[0], state.generation + 1, state.rng)

    def tell_many(
        self,
        populations: np.ndarray,
        fitness: np.ndarray,
        rngs: Sequence[np.random.Generator],
    ) -> np.ndarray:
        """`tell` of many runs of this strategy at once, bit for bit the same.

        Args:
            populations: The runs' populations (runs, n, n_dof, ns, 2).
            fitness: Their scores (runs, n).
            rngs: One generator a run: run r breeds with rngs[r].

        Returns:
            The next populations (runs, children, n_dof, ns, 2), a new array.
        """
        f = np.asarray(fitness, dtype=np.float64)
        if f.shape != populations.shape[:2]:
            raise StickleError(
                f"fitness must have shape {populations.shape[:2]} for these "
                f"populations, got {f.shape}"
            )
        if not np.isfinite(f).all():
            raise StickleError("fitness contains NaN or infinity")
        p = self.params
        ranked = select_many(f, p.top_k)
        children = breed_many(populations, ranked, self.sources)
        mutate_many(children, rngs, p.mutation)
        if not p.elite:
            return children
        rows = np.arange(populations.shape[0])[:, None]
        elite = populations[rows, ranked[:, : p.elite]]
        return np.concatenate([children, elite], axis=1)
