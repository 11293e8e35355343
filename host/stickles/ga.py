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
"""

import json
from dataclasses import dataclass

import numpy as np

from .body import Body
from .config import GA
from .errors import StickleError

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
    return np.argsort(-np.asarray(fitness), kind="stable")[:k]


def crossover(a: np.ndarray, b: np.ndarray, from_a: np.ndarray) -> np.ndarray:
    """Children (..., n_dof, ns, 2): the DOFs where `from_a` ((n_dof,), or one
    row per child (..., n_dof)) is true from parents `a`, the others from `b`."""
    return np.where(from_a[..., None, None], a, b)


def breed(parents: np.ndarray, body: Body) -> np.ndarray:
    """Children (2 k^2, n_dof, ns, 2) of parents (k, n_dof, ns, 2) in rank order.

    For A in parents, for B in parents (A = B included): the left-bred child
    (head, left arm, left leg from A; right arm, right leg from B), then the
    leg-bred child (head and both arms from A; both legs from B).
    """
    k = parents.shape[0]
    pair = np.arange(2 * k * k) // 2  # children 2i, 2i+1 come from pair i
    a, b = pair // k, pair % k  # A and B of each ordered pair (A, B)
    from_a = np.where(
        (np.arange(2 * k * k) % 2 == 0)[:, None],
        body.group_mask(LEFT_FROM_A),
        ~body.group_mask(LEGS_FROM_B),
    )
    return crossover(parents[a], parents[b], from_a)


def mutate(genomes: np.ndarray, rng: np.random.Generator, m: float) -> np.ndarray:
    """A copy (..., 2) with every amplitude and phase moved by uniform [-m, m]
    (one draw over the whole array); phases wrap into [0, 1)."""
    out = genomes + rng.uniform(-m, m, size=genomes.shape)
    phase = np.mod(out[..., 1], 1.0)
    out[..., 1] = np.where(phase < 1.0, phase, 0.0)  # mod may round up to 1
    return out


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
        rng_state = d["rng"]
        bit_generator = getattr(np.random, rng_state["bit_generator"])()
        bit_generator.state = rng_state
        return cls(
            np.array(d["population"], dtype=np.float64),
            int(d["generation"]),
            np.random.Generator(bit_generator),
        )


class PaperGA:
    """The paper's GA for one body and controller size (see the module doc)."""

    def __init__(self, params: GA, body: Body, ns: int):
        self.params = params
        self.body = body
        self.ns = ns

    def init(self, seed: int) -> GAState:
        """Generation 0 drawn from `np.random.default_rng(seed)`."""
        rng = np.random.default_rng(seed)
        p = self.params
        pop = random_genomes(
            rng, p.initial_population, self.body.n_dof, self.ns, p.diversity
        )
        return GAState(pop, 0, rng)

    def ask(self, state: GAState) -> np.ndarray:
        """The genomes to evaluate (population, n_dof, ns, 2) (a copy)."""
        return state.population.copy()

    def tell(self, state: GAState, fitness: np.ndarray) -> GAState:
        """The next generation from the scores (population,) of `ask`'s genomes.

        Children: 2 top_k^2 mutated children, then the best `elite` parents
        unmutated. The given state is not changed except for its generator,
        which the new state shares.
        """
        f = np.asarray(fitness, dtype=np.float64)
        n = state.population.shape[0]
        if f.shape != (n,):
            raise StickleError(
                f"fitness must have shape ({n},) for this population, got {f.shape}"
            )
        if not np.isfinite(f).all():
            raise StickleError("fitness contains NaN or infinity")
        p = self.params
        parents = state.population[select(f, p.top_k)]
        children = mutate(breed(parents, self.body), state.rng, p.mutation)
        nxt = np.concatenate([children, parents[: p.elite]])
        return GAState(nxt, state.generation + 1, state.rng)
