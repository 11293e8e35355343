"""The command line of reading sweeps: `stickles sweep status` and `stickles
sweep report` (registered on `stickles sweep` by stickles.cli). The report's
modules load when a command runs, so that `stickles --help` stays quick."""

from pathlib import Path
from typing import Annotated

import typer

from ..verbosity import console as make_console


def status(db: Annotated[Path, typer.Argument(help="A sweep's results file.")]) -> None:
    """Progress of the sweeps in a results file: done, running, left, ETA."""
    from .sweep import sweep_status

    sweep_status(db, make_console())


def report(
    db: Annotated[Path, typer.Argument(help="A sweep's results file.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Folder for the plots and exports (default: DB-report beside DB)."
        ),
    ] = None,
    sweep: Annotated[
        str | None, typer.Option(help="The sweep's name, for a file holding several.")
    ] = None,
    claims: Annotated[
        str | None,
        typer.Option(
            help="Claims file or shipped name (paper): print and write their "
            "verdicts (docs/claims.md)."
        ),
    ] = None,
    device: Annotated[
        str | None,
        typer.Option(help="OpenCL device for the gait re-simulations."),
    ] = None,
    where: Annotated[
        list[str] | None,
        typer.Option(
            help="KEY=VALUE: report the sub-grid where an axis holds one value "
            "(repeatable), e.g. world.max_joint_speed=4."
        ),
    ] = None,
    force: Annotated[
        bool,
        typer.Option(help="Replace files in --out that are not of the report's kinds."),
    ] = False,
) -> None:
    """Tables, faceted Figure 7, claims' verdicts and index.html of a sweep:
    the last generation's best and the best so far, mean over seeds with 95%
    t intervals, gait statistics of the final bests; CSV (and Parquet with
    pyarrow)."""
    from .sweep import parse_where, sweep_report

    console = make_console()
    keep = parse_where(where or [])
    sweep_report(db, out, sweep, console, claims, device, keep, force)
