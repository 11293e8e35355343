"""The command line of reading results: `stickles show`, `plot`, `export` and
`compare-strategies`, and `stickles sweep status`, `sweep serve` and `sweep
report` (all registered by stickles.cli). The report's modules load when a
command runs, so that `stickles --help` stays quick."""

import json
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from ..cliopts import (
    CLAIMS_HELP,
    QD_RUN,
    Device,
    Force,
    RunId,
    RunPath,
    SweepDb,
    SweepName,
    complete_claims,
    completer,
)
from ..labels import TABLES, X_AXES, plural
from ..limits import check_results
from ..verbosity import console as make_console


def show(
    run: RunPath,
    run_id: RunId = None,
    heatmap: Annotated[
        Path | None,
        typer.Option(help=f"{QD_RUN}: write its archive heatmap (PNG)."),
    ] = None,
) -> None:
    """Summarise a stored run, its generations and archive."""
    from .show import show_run

    show_run(run, run_id, make_console(), heatmap)


def _default_plot(first: Path) -> Path:
    """Where `plot` writes without --out: into the first run folder, or
    beside the first results file."""
    if first.is_dir():
        return first / "figure7.png"
    return first.with_name(f"{first.stem}-figure7.png")


def plot(
    runs: Annotated[list[Path], typer.Argument(help="Run folders or results files.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="The figure to write, .png, .pdf or .svg (default: figure7.png in "
            "the first run folder, or NAME-figure7.png beside the first "
            "results file)."
        ),
    ] = None,
    force: Force = False,
    x: Annotated[
        str,
        typer.Option(
            "--x",
            help=f"{' or '.join(X_AXES)} (stickles evaluated so far).",
            autocompletion=completer(X_AXES),
        ),
    ] = "generation",
) -> None:
    """Best score by generation of many runs (Figure 7).

    Runs are labelled by what differs in their configurations; runs that
    differ only by seed are drawn as their mean with the spread shaded. A
    sweep's file alone is faceted as in `stickles sweep report`."""
    from .plot import plot_runs

    check_results(runs, "plot")
    path, labels = plot_runs(list(runs), out or _default_plot(runs[0]), force, x)
    lines = list(dict.fromkeys(labels))
    shown = "; ".join(lines[:8]) + (
        f"; ... {len(lines) - 8} more" if len(lines) > 8 else ""
    )
    make_console().print(
        f"wrote {path}: {plural(len(labels), 'run')} as "
        f"{plural(len(lines), 'line')} ({shown})",
        soft_wrap=True,
    )


def export(
    db: Annotated[
        Path,
        typer.Argument(
            help="A results file: a sweep's, or a run's run.db (or its folder)."
        ),
    ],
    table: Annotated[
        str,
        typer.Option(
            help=f"{', '.join(TABLES[:-1])} or {TABLES[-1]} (a sweep's).",
            autocompletion=completer(TABLES),
        ),
    ],
    out: Annotated[Path, typer.Option(help="The file to write, .csv or .parquet.")],
    sweep: SweepName = None,
    force: Force = False,
) -> None:
    """Write one table of a results file, as it stands."""
    from ..results.store import store_path
    from .export import export_table

    path, rows = export_table(store_path(db), table, out, sweep, force)
    make_console().print(
        f"wrote {path}: {plural(rows, 'row')} of {table}", soft_wrap=True
    )


def compare_strategies(
    db: SweepDb,
    axis: Annotated[str, typer.Option(help="The axis to compare.")] = "strategy",
    sweep: SweepName = None,
    replay: Annotated[
        Path | None,
        typer.Option(
            help="Also run each value's best run alone into this folder and replay "
            "its last best stickle."
        ),
    ] = None,
    device: Device = None,
) -> None:
    """Compare a sweep's strategies (or an axis) as Markdown.

    Final bests per cell with 95% intervals, Welch tests (Holm-adjusted)
    between the axis's values, and the gait of each value's best run."""
    from .compare import best_runs, compare, markdown, replay_best

    console = make_console()
    check_results([db], f"compare-strategies {db}")
    comparison = compare(db, axis, sweep)
    best = best_runs(db, comparison)
    console.print(markdown(comparison, best), soft_wrap=True, markup=False)
    if replay is not None:
        for page in replay_best(best, replay, Console(quiet=True), device):
            console.print(f"wrote {page}", soft_wrap=True)


def status(
    db: SweepDb,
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
    from ..ranges import check_option
    from .status import status_lines, status_of

    check_option("--every", every)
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
    db: SweepDb,
    port: Annotated[int, typer.Option(help="The port (0: any free one).")] = 8765,
    host: Annotated[
        str,
        typer.Option(
            help="The address to listen on: 127.0.0.1 (this machine only) by "
            "default; any other address needs --allow-remote."
        ),
    ] = "127.0.0.1",
    allow_remote: Annotated[
        bool,
        typer.Option(
            help="Let --host be an address other machines reach: anyone who "
            "reaches it reads the page, and each replay link re-simulates a "
            "generation on this machine."
        ),
    ] = False,
    sweep: SweepName = None,
    claims: Annotated[
        str | None,
        typer.Option(
            help=f"{CLAIMS_HELP}: show each claim's verdict once its cells' runs "
            "are done.",
            autocompletion=complete_claims,
        ),
    ] = None,
) -> None:
    """A live page of the sweep (progress, ETA, cells' best so far with their
    replays, Figure 7, summary, claims' verdicts), read-only, updating itself;
    Ctrl-C stops it."""
    from .serve import make_server

    server = make_server(db, host, port, sweep, claims, allow_remote)
    bound = server.server_address[1]
    shown = f"[{host}]" if ":" in host else host
    make_console().print(
        f"serving {db} on http://{shown}:{bound}/ (read-only; Ctrl-C stops)",
        soft_wrap=True,
    )
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


def report(
    db: SweepDb,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Folder for the plots and exports (default: DB-report beside DB)."
        ),
    ] = None,
    sweep: SweepName = None,
    claims: Annotated[
        str | None,
        typer.Option(
            help=f"{CLAIMS_HELP}: print and write their verdicts.",
            autocompletion=complete_claims,
        ),
    ] = None,
    device: Device = None,
    where: Annotated[
        list[str] | None,
        typer.Option(
            help="KEY=VALUE: report the sub-grid where an axis holds one value "
            "(repeatable), e.g. world.max_joint_speed=4."
        ),
    ] = None,
    force: Force = False,
) -> None:
    """Tables, faceted Figure 7, claims' verdicts and index.html of a sweep:
    the last generation's best and the best so far, mean over seeds with 95%
    t intervals, gait statistics of the final bests; CSV (and Parquet with
    pyarrow)."""
    from .sweep import parse_where, sweep_report

    console = make_console()
    keep = parse_where(where or [])
    sweep_report(db, out, sweep, console, claims, device, keep, force)
