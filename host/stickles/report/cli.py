"""The command line of reading sweeps: `stickles sweep status`, `stickles
sweep serve` and `stickles sweep report` (registered on `stickles sweep` by
stickles.cli). The report's modules load when a command runs, so that
`stickles --help` stays quick."""

import json
import time
from pathlib import Path
from typing import Annotated

import typer

from ..verbosity import console as make_console


def status(
    db: Annotated[Path, typer.Argument(help="A sweep's results file.")],
    json_out: Annotated[
        bool,
        typer.Option(
            "--json", help="One JSON object (format 1, see stickles.report.status)."
        ),
    ] = False,
    watch: Annotated[
        bool,
        typer.Option(
            help="Again every --every seconds until every sweep is done "
            "(Ctrl-C ends it sooner); with --json, one object a line."
        ),
    ] = False,
    every: Annotated[
        float, typer.Option(help="Seconds between two looks with --watch.")
    ] = 2.0,
) -> None:
    """Progress of the sweeps in a results file: runs done, running,
    interrupted and left, generations, the rate and the ETA."""
    from ..errors import StickleError
    from .status import status_lines, status_of

    if not every > 0:
        raise StickleError(f"--every must be above 0 s, got {every}")
    console = make_console()
    cache: dict = {}
    try:
        while True:
            now = status_of(db, cache)
            if json_out:
                print(json.dumps(now), flush=True)
            else:
                for line in status_lines(now):
                    console.print(line, soft_wrap=True)
            sweeps = now["sweeps"]
            done = all(s["runs"]["done"] == s["runs"]["total"] for s in sweeps)
            if not watch or (sweeps or not now["writer"]["alive"]) and done:
                return
            time.sleep(every)
    except KeyboardInterrupt:
        return


def serve(
    db: Annotated[Path, typer.Argument(help="A sweep's results file.")],
    port: Annotated[int, typer.Option(help="The port (0: any free one).")] = 8765,
    host: Annotated[
        str, typer.Option(help="The address to listen on (this machine only).")
    ] = "127.0.0.1",
    sweep: Annotated[
        str | None, typer.Option(help="The sweep's name, for a file holding several.")
    ] = None,
    claims: Annotated[
        str | None,
        typer.Option(
            help="Claims file or shipped name (paper): show each claim's verdict "
            "once its cells' runs are done (docs/claims.md)."
        ),
    ] = None,
) -> None:
    """A live page of the sweep (progress, ETA, cells' best so far with their
    replays, Figure 7, summary, claims' verdicts), read-only, updating itself;
    Ctrl-C stops it."""
    from .serve import make_server

    server = make_server(db, host, port, sweep, claims)
    bound = server.server_address[1]
    make_console().print(
        f"serving {db} on http://{host}:{bound}/ (read-only; Ctrl-C stops)",
        soft_wrap=True,
    )
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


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
