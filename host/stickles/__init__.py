"""stickles: evolve crawling stick figures in Stickleworld.

The small public API: `load_body`, `load_world`, `evaluate` (any engine),
`get_engine`; the GA is `stickles.strategies.ga.PaperGA`, runs are in
`stickles.store`.
"""

from importlib.metadata import PackageNotFoundError, version

from .body import Body, load_body
from .engines import evaluate, get_engine
from .errors import StickleError
from .world import World, load_world

try:
    __version__ = version("stickles")
except PackageNotFoundError:  # running from a checkout without installing
    __version__ = "0+unknown"

__all__ = [
    "Body",
    "StickleError",
    "World",
    "evaluate",
    "get_engine",
    "load_body",
    "load_world",
    "__version__",
]
