"""Evaluating genomes: one interface, several backends,
`evaluate(genomes, body, world, engine=...)`.

    base       what every engine takes and returns (Job, Evaluation, State)
               and must provide (the Engine protocol and its capabilities)
    reference  the numpy reference engine (docs/physics.md, clear)
    opencl     the OpenCL engine (kernels/stickleworld.cl)
    layout     jobs packed into the kernel's buffers, the gene lanes
    inputs     the host-computed inputs both engines share (float64, rounded
               once to the working precision) and the genomes' check
    icd        OpenCL platforms installed from the package index (Intel's
               runtime, Oclgrind) registered with the ICD loader

ENGINES: each engine by name (`EngineEntry`: its class, loaded when first
asked for, its default precision and its options); the command line's engine
choices and the bench's engine names are built from it.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..body import Body
from ..errors import StickleError
from ..world import World
from .base import Engine, Evaluation, Job, State
from .inputs import check_genomes


def _opencl() -> type[Engine]:
    # pyopencl loads only when an OpenCL engine is asked for
    from .opencl import OpenCLEngine

    return OpenCLEngine


def _numpy() -> type[Engine]:
    from .reference import ReferenceEngine

    return ReferenceEngine


@dataclass(frozen=True)
class EngineEntry:
    """An engine: its class, loaded when first asked for (`load`); the
    precision it runs in when given none; the options its class takes besides
    the precision; whether it has a full-speed build (fast math, not
    bit-identical: `stickles bench`'s `-fast` names)."""

    load: Callable[[], type[Engine]]
    precision: str
    options: tuple[str, ...] = ()
    fast: bool = False


# the first is the default engine
ENGINES: dict[str, EngineEntry] = {
    "opencl": EngineEntry(_opencl, "float32", ("device",), fast=True),
    "numpy": EngineEntry(_numpy, "float64"),
}
DEFAULT_ENGINE = next(iter(ENGINES))


def _entry(name: str) -> EngineEntry:
    if name not in ENGINES:
        raise StickleError(f"unknown engine {name!r}: use one of {', '.join(ENGINES)}")
    return ENGINES[name]


def engine_class(name: str) -> type[Engine]:
    """The engine class called `name`; an unknown name fails listing the valid
    ones."""
    return _entry(name).load()


def get_engine(name: str = DEFAULT_ENGINE, precision: str | None = None, **options):
    """An engine instance by name; an unknown name fails listing the valid ones.

    options: engine-specific settings (the OpenCL engine takes `device`); an
    option given as None is left to the engine's default.
    """
    entry = _entry(name)
    options = {k: v for k, v in options.items() if v is not None}
    foreign = sorted(set(options) - set(entry.options))
    if foreign:
        owners = [n for n, e in ENGINES.items() if set(foreign) <= set(e.options)]
        theirs = f"it is the {owners[0]} engine's" if owners else "no engine takes it"
        raise StickleError(
            f"engine {name!r} takes no {', '.join(foreign)} option: {theirs}"
        )
    make: Callable[..., Engine] = entry.load()  # (precision, **options)
    return make(precision or entry.precision, **options)


def default_precision(name: str) -> str:
    """The precision engine `name` uses when none is given (builds nothing)."""
    return _entry(name).precision


def evaluate(
    genomes: np.ndarray,
    body: Body,
    world: World,
    engine: str = DEFAULT_ENGINE,
    precision: str | None = None,
    record: tuple[int, ...] = (),
    descriptors: bool = False,
) -> Evaluation:
    """Fitness of a batch of genomes (batch, n_dof, ns, 2) in one world.

    record: indices of stickles whose per-frame vertices and contacts are kept;
    descriptors: return the contact shares too (`Evaluation.shares`).
    """
    g = check_genomes(genomes, body)
    for i in record:
        if not 0 <= i < g.shape[0]:
            raise StickleError(f"record index {i} outside the batch of {g.shape[0]}")
    job = Job(g, body, world, tuple(record), descriptors)
    return get_engine(engine, precision).evaluate(job)


__all__ = [
    "ENGINES",
    "Engine",
    "EngineEntry",
    "Evaluation",
    "Job",
    "State",
    "default_precision",
    "engine_class",
    "evaluate",
    "get_engine",
]
