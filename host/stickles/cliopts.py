"""The command line's shared pieces, written once for every folder's cli.py:
the options several commands take (`Annotated` types), the choices built from
the registries (strategies, engines, precisions) and the help panels (a
count option's range is stickles.ranges.CLI's, checked by its check_option).
"""

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, TypeAlias, get_args

import typer

from .config import Precision
from .engines import ENGINES
from .strategies.registry import QD_STRATEGIES, STRATEGIES

RUNS, SWEEPS, CHECKS = "Runs", "Sweeps", "Checks and speed"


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
SweepName = Annotated[
    str | None, typer.Option(help="The sweep's name, for a file holding several.")
]
Device = Annotated[
    str | None,
    typer.Option(
        help="OpenCL device, 'P:D' or a name substring (see `stickles devices`; "
        "default: PYOPENCL_CTX, else PoCL's CPU device)."
    ),
]
Force = Annotated[
    bool, typer.Option(help="Replace an existing output of another kind.")
]
