"""The command line's shared pieces, written once for every folder's cli.py:
the options several commands take (`Annotated` types), the choices built from
the registries (strategies, engines, precisions) and from the shipped configs
(body, world, experiment and sweep names, completed by the shell), and the
verbosity options every command takes (`with_verbosity`; a count option's
range is stickles.ranges.CLI's, checked by its check_option).
"""

import functools
import inspect
from collections.abc import Callable, Iterable
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeAlias, get_args

import typer

from .config import Precision
from .engines import ENGINES
from .errors import StickleError
from .resources import shipped_names
from .strategies.registry import QD_STRATEGIES, STRATEGIES
from .verbosity import set_verbosity


def _choices(name: str, values) -> type[StrEnum]:
    """A str enum of `values` (a member's name: its value, `-` as `_`)."""
    return StrEnum(name, {v.replace("-", "_"): v for v in values})  # type: ignore[return-value]


if TYPE_CHECKING:  # members made at run time, from the registries
    EngineName: TypeAlias = StrEnum
    StrategyName: TypeAlias = StrEnum
    PrecisionName: TypeAlias = StrEnum
else:
    EngineName = _choices("EngineName", ENGINES)
    StrategyName = _choices("StrategyName", STRATEGIES)
    PrecisionName = _choices("PrecisionName", get_args(Precision))

# a quality-diversity run, in help texts: "A map-elites or cma-me run"
QD_RUN = f"A {' or '.join(QD_STRATEGIES)} run"

RunPath = Annotated[Path, typer.Argument(help="Run folder (or results file).")]
RunId = Annotated[
    str | None,
    typer.Option(help="Run id or a unique prefix, for a file holding several runs."),
]
SweepDb = Annotated[Path, typer.Argument(help="A sweep's results file.")]
ResultsFile = Annotated[
    Path,
    typer.Argument(
        help="A results file: a sweep's, one holding several, a run's run.db (or "
        "its run folder)."
    ),
]
SweepName = Annotated[
    str | None, typer.Option(help="The sweep's name, for a file holding several.")
]
Device = Annotated[
    str | None,
    typer.Option(
        help="OpenCL device: a platform's name (pocl, intel, oclgrind, nvidia), "
        "'P:D' or a name substring (see `stickles devices`; default: "
        "PYOPENCL_CTX, else PoCL's CPU device)."
    ),
]
Force = Annotated[
    bool, typer.Option(help="Replace an existing output of another kind.")
]


def completer(names: Iterable[str]) -> Callable[[str], list[str]]:
    """A shell-completion callback offering those of `names` that start with
    what has been typed."""
    choices = tuple(names)

    def complete(incomplete: str) -> list[str]:
        return [n for n in choices if n.startswith(incomplete)]

    return complete


def _shipped(kind: str, what: str) -> Any:
    """An option naming a shipped config of `kind` or a .toml file; its help
    lists the shipped names and the shell completes them."""
    names = shipped_names(kind)
    return typer.Option(
        help=f"{what} ({', '.join(names)}) or a .toml file.",
        autocompletion=completer(names),
    )


Body = Annotated[str | None, _shipped("bodies", "Body name")]
World = Annotated[str | None, _shipped("worlds", "World name")]
SWEEP_NAMES = shipped_names("sweeps")
SweepFile = Annotated[
    str,
    typer.Argument(
        help=f"Sweep file or shipped name ({', '.join(SWEEP_NAMES)}).",
        autocompletion=completer(SWEEP_NAMES),
    ),
]
EXPERIMENT_HELP = (
    f"Experiment file or shipped name ({', '.join(shipped_names('experiments'))}; "
    "default: the paper's numbers)."
)
complete_experiment = completer(shipped_names("experiments"))
CLAIMS_HELP = f"Claims file or shipped name ({', '.join(shipped_names('claims'))})"
complete_claims = completer(shipped_names("claims"))

Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Print errors only.")]
Verbose = Annotated[
    int,
    typer.Option(
        "--verbose",
        "-v",
        count=True,
        show_default=False,
        help="Also the log (-vv: debug).",
    ),
]


def apply_verbosity(quiet: bool, verbose: int, given_only: bool = False) -> None:
    """Set the verbosity from -q/-v (given_only: only if one was given, so a
    command's defaults keep what `stickles -q` set)."""
    if quiet and verbose:
        raise StickleError("--quiet and --verbose contradict each other")
    if quiet or verbose or not given_only:
        set_verbosity(-1 if quiet else verbose)


def with_verbosity(command: Callable[..., Any]) -> Callable[..., Any]:
    """`command` also taking -q and -v after its name (`stickles evolve -q`),
    as `stickles -q evolve` does."""
    signature = inspect.signature(command)
    extra = [
        inspect.Parameter("quiet", inspect.Parameter.KEYWORD_ONLY, default=False),
        inspect.Parameter("verbose", inspect.Parameter.KEYWORD_ONLY, default=0),
    ]

    @functools.wraps(command)
    def run(*args: Any, quiet: bool = False, verbose: int = 0, **kwargs: Any) -> Any:
        apply_verbosity(quiet, verbose, given_only=True)
        return command(*args, **kwargs)

    run.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=[*signature.parameters.values(), *extra]
    )
    run.__annotations__ = {
        **command.__annotations__,
        "quiet": Quiet,
        "verbose": Verbose,
    }
    return run
