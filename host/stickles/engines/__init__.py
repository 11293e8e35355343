"""Evaluating genomes: one interface, several backends,
`evaluate(genomes, body, world, engine=...)`.

    base       what every engine takes and returns (Job, Evaluation, State)
    reference  the numpy reference engine (docs/physics.md, clear)
    opencl     the OpenCL engine (kernels/stickleworld.cl)
    layout     jobs packed into the kernel's buffers, the gene lanes
"""

import numpy as np

from ..body import Body
from ..errors import StickleError
from ..tables import check_genomes
from ..world import World
from .base import Evaluation, Job, State

ENGINES = ("opencl", "numpy")
DEFAULT_ENGINE = "opencl"


def get_engine(name: str = DEFAULT_ENGINE, precision: str | None = None, **options):
    """An engine instance by name; an unknown name fails listing the valid ones.

    options: engine-specific settings (the OpenCL engine takes `device`); an
    option given as None is left to the engine's default.
    """
    options = {k: v for k, v in options.items() if v is not None}
    if name == "numpy":
        from .reference import ReferenceEngine

        if options:
            raise StickleError(
                f"engine 'numpy' takes no {', '.join(sorted(options))} option: "
                "it is the opencl engine's"
            )
        return ReferenceEngine(precision)
    if name == "opencl":
        from .opencl import OpenCLEngine

        return OpenCLEngine(precision, **options)
    raise StickleError(f"unknown engine {name!r}: use one of {', '.join(ENGINES)}")


def default_precision(name: str) -> str:
    """The precision engine `name` uses when none is given (builds nothing)."""
    if name == "numpy":
        from .reference import ReferenceEngine

        return ReferenceEngine.default_precision
    if name == "opencl":
        from .opencl import OpenCLEngine

        return OpenCLEngine.default_precision
    raise StickleError(f"unknown engine {name!r}: use one of {', '.join(ENGINES)}")


def evaluate(
    genomes: np.ndarray,
    body: Body,
    world: World,
    engine: str = DEFAULT_ENGINE,
    precision: str | None = None,
    record: tuple[int, ...] = (),
) -> Evaluation:
    """Fitness of a batch of genomes (batch, n_dof, ns, 2) in one world.

    record: indices of stickles whose per-frame vertices and contacts are kept.
    """
    g = check_genomes(genomes, body)
    for i in record:
        if not 0 <= i < g.shape[0]:
            raise StickleError(f"record index {i} outside the batch of {g.shape[0]}")
    return get_engine(engine, precision).evaluate(Job(g, body, world, tuple(record)))


__all__ = [
    "ENGINES",
    "Evaluation",
    "Job",
    "State",
    "default_precision",
    "evaluate",
    "get_engine",
]
