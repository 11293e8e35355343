"""Evaluating genomes: one interface, several backends,
`evaluate(genomes, body, world, engine=...)`.

    base       what every engine takes and returns (Job, Evaluation, State)
               and must provide (the Engine protocol and its capabilities)
    reference  the numpy reference engine (docs/physics.md, clear)
    opencl     the OpenCL engine (kernels/stickleworld.cl)
    layout     jobs packed into the kernel's buffers, the gene lanes

ENGINES: the engine classes by name, loaded when first asked for.
"""

from collections.abc import Callable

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


ENGINES: dict[str, Callable[[], type[Engine]]] = {"opencl": _opencl, "numpy": _numpy}
DEFAULT_ENGINE = "opencl"


def engine_class(name: str) -> type[Engine]:
    """The engine class called `name`; an unknown name fails listing the valid
    ones."""
    if name not in ENGINES:
        raise StickleError(f"unknown engine {name!r}: use one of {', '.join(ENGINES)}")
    return ENGINES[name]()


def get_engine(name: str = DEFAULT_ENGINE, precision: str | None = None, **options):
    """An engine instance by name; an unknown name fails listing the valid ones.

    options: engine-specific settings (the OpenCL engine takes `device`); an
    option given as None is left to the engine's default.
    """
    make: Callable[..., Engine] = engine_class(name)  # (precision, **options)
    options = {k: v for k, v in options.items() if v is not None}
    if name == "numpy" and options:
        raise StickleError(
            f"engine 'numpy' takes no {', '.join(sorted(options))} option: "
            "it is the opencl engine's"
        )
    return make(precision, **options)


def default_precision(name: str) -> str:
    """The precision engine `name` uses when none is given (builds nothing)."""
    return engine_class(name).default_precision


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
    "Evaluation",
    "Job",
    "State",
    "default_precision",
    "engine_class",
    "evaluate",
    "get_engine",
]
