"""How much the command line says: `-q` (errors only), the default, `-v` (the
library's log at INFO) or `-vv` (DEBUG).

The library never prints on its own: what a user of the Python API may want to
silence goes to the `stickles` logger (`logging.getLogger("stickles")`), and
the commands' own output goes to `console()`, silent under `-q`. A library
that logs on its own (Dask's `distributed`) is silent by default on the
command line and logs at INFO under -v, DEBUG under -vv
(`route_library_log`).
"""

import logging

from rich.console import Console
from rich.logging import RichHandler

LOGGER = "stickles"
_state = {"level": 0, "set": 0}  # level: -1 quiet, 0 default, 1 -v, 2 -vv
SILENT = logging.CRITICAL + 1


def set_verbosity(level: int) -> None:
    """Set the command line's verbosity (-1 .. 2) and route the `stickles`
    logger to stderr at WARNING, ERROR (quiet), INFO (-v) or DEBUG (-vv)."""
    _state["level"] = max(-1, min(2, level))
    _state["set"] = 1
    log = logging.getLogger(LOGGER)
    log.handlers = [RichHandler(console=Console(stderr=True), show_path=False)]
    log.propagate = False
    log.setLevel(
        {-1: logging.ERROR, 0: logging.WARNING, 1: logging.INFO, 2: logging.DEBUG}[
            _state["level"]
        ]
    )


def route_library_log(name: str) -> None:
    """Under the command line (once set_verbosity has run), logger `name`
    and its handlers at the verbosity's level for a library's own log:
    silent by default and under -q, INFO under -v, DEBUG under -vv. A
    Python API user's logging is left as it is."""
    if not _state["set"]:
        return
    level = {-1: SILENT, 0: SILENT, 1: logging.INFO, 2: logging.DEBUG}[_state["level"]]
    log = logging.getLogger(name)
    log.setLevel(level)
    for handler in log.handlers:
        handler.setLevel(level)


def console() -> Console:
    """Where a command prints: stdout, unhighlighted, silent under `-q`."""
    return Console(highlight=False, quiet=_state["level"] < 0)
