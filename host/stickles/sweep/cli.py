"""The command line of running sweeps: `stickles sweep run` and `stickles worker`
(registered by stickles.cli; `sweep status`, `sweep serve` and `sweep report`
are stickles.report.cli's)."""

from pathlib import Path
from typing import Annotated

import typer

from ..cliopts import Device, SweepFile, with_verbosity
from ..labels import plural
from ..verbosity import console as make_console
from .address import CONNECT_TIMEOUT

sweep_app = typer.Typer(
    no_args_is_help=True,
    help="Parameter sweeps: many runs into one results file.",
    rich_markup_mode=None,
)


def _share(part: float, whole: float) -> str:
    return f"{100 * part / whole:.0f}%" if whole > 0 else "-"


@sweep_app.command("run")
@with_verbosity
def run(
    file: SweepFile,
    db: Annotated[
        Path | None,
        typer.Option(
            help="Results file (default: runs/NAME.db); run again to finish it."
        ),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Dask scheduler, tcp://HOST:PORT (default: run here); given up "
            f"after {CONNECT_TIMEOUT} s unreached."
        ),
    ] = None,
    shard_runs: Annotated[
        int | None,
        typer.Option(
            help="Runs per shard (default: enough for 4096 stickles a launch)."
        ),
    ] = None,
    device: Device = None,
    dry_run: Annotated[
        bool,
        typer.Option(
            help="List the cells, runs and shards and estimate the time (from the "
            "results file's finished runs, else a calibration of about a second "
            "on this device); run no sweep."
        ),
    ] = False,
) -> None:
    """Run a sweep's unfinished runs: here, or on a Dask cluster."""
    from .driver import check_options, run_sweep
    from .plan import plan_lines, plan_sweep
    from .spec import load_sweep

    sweep = load_sweep(file)
    db = check_options(
        sweep,
        db or Path("runs") / f"{sweep.spec.name}.db",
        shard_runs,
        scheduler,
        device,
    )
    console = make_console()
    if dry_run:
        for line in plan_lines(sweep, plan_sweep(sweep, db, shard_runs, device)):
            console.print(line, soft_wrap=True, markup=False)
        return
    try:
        out = run_sweep(sweep, db, shard_runs, scheduler, device, console)
    except KeyboardInterrupt:
        console.print(
            f"interrupted: every run is kept at its last written generation; "
            f"finish them "
            f"with `stickles sweep run {file} --db {db}`",
            soft_wrap=True,
        )
        raise typer.Exit(130) from None
    t = out.timings
    host = t.wall - t.kernel
    console.print(
        f"{plural(out.written, 'run')} written in {out.wall_seconds:.1f} s "
        f"({out.skipped} were done, {out.resumed} continued from their last "
        f"written generation, {out.total} in all), {plural(out.shards, 'shard')}",
        soft_wrap=True,
    )
    if out.shards:
        console.print(
            f"shard time {t.wall:.1f} s: kernel {t.kernel:.1f} s "
            f"({_share(t.kernel, t.wall)}), host {host:.1f} s: GA {t.ga:.1f} s, "
            f"gene coefficients {t.genes:.1f} s, transfers and first-launch "
            f"compiles {t.transfer - t.genes:.1f} s, "
            f"kernel builds {t.build:.1f} s; writing the store "
            f"{out.store_seconds:.2f} s",
            soft_wrap=True,
        )
    console.print(f"next: stickles sweep report {db}", soft_wrap=True)


def worker(
    scheduler: Annotated[
        str,
        typer.Option(
            help=f"Dask scheduler, tcp://HOST:PORT; given up after {CONNECT_TIMEOUT} "
            "s unreached."
        ),
    ],
    device: Device = None,
    name: Annotated[str | None, typer.Option(help="The worker's name.")] = None,
) -> None:
    """A Dask worker that runs a sweep's shards.

    It builds the kernel first, then joins the scheduler."""
    from .dask import serve_worker

    console = make_console()

    def ready(device_name: str) -> None:
        console.print(
            f"kernel ready on {device_name}; joining {scheduler}", soft_wrap=True
        )

    try:
        serve_worker(scheduler, device, name, ready)
    except KeyboardInterrupt:
        console.print("worker stopped")
        raise typer.Exit(130) from None
