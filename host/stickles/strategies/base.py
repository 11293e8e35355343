"""What every strategy offers, and what the evolution strategies share.

    strategy = make_strategy(setup)          # stickles.strategies.registry
    state = strategy.init(seed)              # generation 0, drawn from the seed
    genomes = strategy.ask(state)            # (population, n_dof, ns, 2)
    state = strategy.tell(state, evaluation) # the engine's Evaluation: the next
    checkpoint = strategy.checkpoint(state)  # a stickles.results.records.Checkpoint
    state = strategy.restore(checkpoint)     # the same future, bit for bit

`tell` is given what the engine returns (stickles.engines.base.Evaluation):
the fitness (population,), and the contact shares (population,
len(GROUPS)) where the job asked for them. A quality-diversity strategy
(`QualityDiversity`: MAP-Elites, CMA-ME) reads the shares too, so its runs
ask the engine for them (`Job.descriptors`), and its state holds an archive
of elites (stickles.results.elites), a generation's change of which the run
stores with the generation (`archive_step`). One run's step, whatever its
strategy, is stickles.strategies.stepper's.

A state holds `population` (the genomes `ask` gives, not yet evaluated) and
`generation`. `tell` leaves the state it is given unchanged, so a failed
commit can tell again. All randomness comes from one numpy Generator seeded
with the run's seed. A checkpoint's JSON part (`Checkpoint.strategy_state`) is, for the
paper's GA, its generator's state (as ever), and for the other strategies a
self-describing object {"strategy": NAME, "format": N, ...}.
"""

import base64
from typing import Any, Protocol, runtime_checkable

import numpy as np
from threadpoolctl import ThreadpoolController

from ..engines.base import Evaluation
from ..errors import StickleError
from ..results.elites import ArchiveStep, Elites
from ..results.records import Checkpoint
from ..results.values import from_blob
from .ga import wrap_phases

_THREADS: list[ThreadpoolController] = []  # one, made at the first use
PICKLED_CMA = 1  # the CMA-ES checkpoint format that held a pickle: never loaded


def pickled_checkpoint(checkpoint: Checkpoint) -> bool:
    """Whether a checkpoint is an older stickles' pickled CMA-ES state (told
    apart here, without importing cma)."""
    d = checkpoint.strategy_state
    return d.get("strategy") == "cma-es" and d.get("format") == PICKLED_CMA


def one_blas_thread():
    """A context in which BLAS and LAPACK calls run on one thread."""
    if not _THREADS:
        _THREADS.append(ThreadpoolController())
    return _THREADS[0].limit(limits=1, user_api="blas")


class Strategy(Protocol):
    """A search strategy, driven by ask and tell (see the module's doc).

    Attributes:
        name: The strategy's name in the registry (`paper`, `cma-es`, ...).
    """

    name: str

    def init(self, seed: int) -> Any:
        """Generation 0's state, every draw from a generator of `seed`.

        Args:
            seed: The run's seed.
        """
        ...

    def ask(self, state: Any) -> np.ndarray:
        """The genomes to evaluate, (population, n_dof, ns, 2).

        Args:
            state: The strategy's state (from `init`, `tell` or `restore`).
        """
        ...

    def tell(self, state: Any, evaluation: Evaluation) -> Any:
        """The next state, from the engine's evaluation of `ask`'s genomes.

        Args:
            state: The state `ask` was given; left unchanged.
            evaluation: What the engine returned for those genomes.
        """
        ...

    def checkpoint(self, state: Any) -> Checkpoint:
        """What `restore` needs to go on from `state`, bit for bit.

        Args:
            state: The strategy's state.
        """
        ...

    def restore(self, checkpoint: Checkpoint) -> Any:
        """The state a checkpoint was made from.

        Args:
            checkpoint: What `checkpoint` returned (or a stored run's).
        """
        ...


@runtime_checkable
class QualityDiversity(Protocol):
    """A strategy that reads every stickle's contact shares (population,
    len(stickles.limbs.GROUPS)) with its fitness, keeping an archive."""

    name: str
    descriptors: bool

    def elites(self, state: Any) -> Elites:
        """The archive's elites now.

        Args:
            state: The strategy's state.
        """
        ...

    def archive_step(self, state: Any) -> ArchiveStep:
        """The archive's change in the generation `state` was told.

        Args:
            state: The state `tell` returned.
        """
        ...


def to_genomes(x: np.ndarray, n_dof: int, ns: int) -> np.ndarray:
    """Search points (population, n_dof * ns * 2) as genomes (population,
    n_dof, ns, 2), phases wrapped into [0, 1) (the controller is periodic)."""
    g = np.array(x, dtype=np.float64).reshape(-1, n_dof, ns, 2)
    wrap_phases(g[..., 1])
    return g


def array_json(a: np.ndarray) -> dict:
    """A float64 array as JSON: its shape and its little-endian bytes (base64)."""
    a = np.ascontiguousarray(a, dtype="<f8")
    return {"shape": list(a.shape), "f8": base64.b64encode(a.tobytes()).decode()}


def json_array(d: dict, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """`d[key]` as `array_json` wrote it, checked to have `shape` and finite
    numbers (a writable float64 copy); anything else is a StickleError."""
    a = d.get(key)
    where = f"its checkpoint's {key!r}"
    if not isinstance(a, dict) or not isinstance(a.get("f8"), str):
        raise StickleError(f"{where} is not an array")
    try:
        raw = base64.b64decode(a["f8"], validate=True)
    except ValueError:
        raise StickleError(f"{where} is not base64") from None
    if a.get("shape") != list(shape):
        raise StickleError(f"{where} has shape {a.get('shape')}, not {list(shape)}")
    return from_blob(list(shape), raw, where)


def checked_int(d: dict, key: str, low: int, high: int) -> int:
    """`d[key]`, an integer in [low, high] (not a bool), or a StickleError."""
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
        raise StickleError(
            f"its checkpoint's {key!r} must be an integer in [{low}, {high}], got {v!r}"
        )
    return v


def generator_state(rng: np.random.Generator) -> dict:
    """A generator's state as a JSON-able dict (stickles.strategies.ga.generator's
    inverse)."""
    return dict(rng.bit_generator.state)


def state_of(checkpoint: Checkpoint, name: str, version: int | None) -> dict:
    """A checkpoint's strategy object, checked to be `name`'s format `version`
    (None: a state without a format, the paper GA's)."""
    d = checkpoint.strategy_state
    if not isinstance(d, dict):
        raise StickleError("the run's checkpoint state is not a JSON object")
    found = d.get("strategy", "paper")
    if found != name or d.get("format") != version:
        raise StickleError(
            f"the run's checkpoint holds a {found!r} state of format "
            f"{d.get('format')}, not {name!r} format {version}"
        )
    return d
