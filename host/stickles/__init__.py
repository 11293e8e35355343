"""stickles: evolve crawling stick figures in Stickleworld.

The small public API: `load_body`, `load_world`, `evaluate` (any engine),
`get_engine`; your own optimiser's `Problem` (flat vectors in, metres out)
and `Recorder` (its run stored as ours are), both in `stickles.problem`; the
GA is `stickles.strategies.ga.PaperGA`, runs are in `stickles.results.store`,
what produced each is `stickles.results.provenance`'s; the version is
`__version__`. The library prints nothing on its own: its log is the
`stickles` logger (`stickles.verbosity`).
"""

from ._version import __version__
from .body import Body, load_body
from .engines import evaluate, get_engine
from .errors import StickleError
from .problem import Problem, Recorder
from .world import World, load_world

__all__ = [
    "Body",
    "Problem",
    "Recorder",
    "StickleError",
    "World",
    "evaluate",
    "get_engine",
    "load_body",
    "load_world",
    "__version__",
]
