"""The `stickles` command line: the app, assembled from each folder's
commands (its `cli` module: report/ show, plot, export, compare-strategies and
`sweep status|serve|report`; replay/ replay and record; benchmark/ bench,
verify and devices; sweep/ `sweep run` and worker), with `evolve`, `stickles
config show` and `--version` here; the options they share are
stickles.cliopts's.

Shell completion: `stickles --install-completion`. `-q` prints errors only,
`-v`/`-vv` the library's log (stickles.verbosity), before the command's name
or after it.

Every `StickleError` (a bad config, an unknown engine, a missing run folder)
ends the command with one red line `error: ...` on stderr and exit status 2.
"""

import dataclasses
import sys
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, cast

import numpy as np
import typer
from rich.console import Console

try:  # typer >= 0.22 carries its own copy of click
    from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
except ImportError:
    from click.exceptions import (  # type: ignore[assignment]
        ClickException,
        NoArgsIsHelpError,
        UsageError,
    )
from rich.text import Text

from ._version import __version__
from .benchmark import cli as checks
from .cliopts import (
    EXPERIMENT_HELP,
    Body,
    Device,
    EngineName,
    PrecisionName,
    Quiet,
    StrategyName,
    Verbose,
    World,
    apply_verbosity,
    complete_experiment,
    with_verbosity,
)
from .config import Experiment, Precision, load_experiment
from .engines import DEFAULT_ENGINE, default_precision
from .errors import StickleError
from .replay import cli as watching
from .report import cli as reading
from .results.provenance import package_version
from .strategies.registry import DEFAULT_STRATEGY
from .sweep.cli import sweep_app, worker
from .tomlio import dumps, parse_assignments, to_table
from .verbosity import console as _console

# plain help (no rich boxes): it fits 80 columns and pastes into a page
app = typer.Typer(
    no_args_is_help=True,
    help="Evolve crawling stick figures in Stickleworld.",
    rich_markup_mode=None,
)
config_app = typer.Typer(
    no_args_is_help=True,
    help="The experiment a command would run, as TOML.",
    rich_markup_mode=None,
)


def _value(choice: StrEnum | None) -> str | None:
    return None if choice is None else choice.value


def version_text() -> str:
    """What `stickles --version` prints: the package's version, numpy's and
    pyopencl's, and each OpenCL platform's (or why there is none)."""
    from .engines.opencl import list_platforms

    pyopencl = package_version("pyopencl")
    lines = [
        f"stickles {__version__}",
        f"numpy {np.__version__}",
        f"pyopencl {pyopencl or 'not installed'}",
    ]
    try:
        platforms = list_platforms()
    except StickleError as e:  # pyopencl installed but not importable
        platforms, why = [], str(e)
    else:
        why = "none found (the numpy engine needs none: --engine numpy)"
    lines += [f"OpenCL platform: {p}" for p in platforms] or [f"OpenCL platform: {why}"]
    return "\n".join(lines)


def _version(value: bool) -> None:
    if value:
        _console().print(version_text(), soft_wrap=True, markup=False)
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_version,
            is_eager=True,
            help="Print the version, numpy's, pyopencl's and the OpenCL "
            "platforms', and exit.",
        ),
    ] = False,
    quiet: Quiet = False,
    verbose: Verbose = 0,
) -> None:
    """Evolve crawling stick figures in Stickleworld."""
    apply_verbosity(quiet, verbose)


SET_HELP = (
    "Any experiment key, dotted (ga.mutation=0.2, cma_es.sigma0=0.3); "
    "repeatable; see `stickles config show`."
)
Assignments = Annotated[
    list[str] | None, typer.Option("--set", metavar="KEY=VALUE", help=SET_HELP)
]


@app.command()
@with_verbosity
def evolve(
    config: Annotated[
        str | None,
        typer.Option(help=EXPERIMENT_HELP, autocompletion=complete_experiment),
    ] = None,
    body: Body = None,
    world: World = None,
    ns: Annotated[int | None, typer.Option(help="Sines per joint (NS).")] = None,
    generations: Annotated[int | None, typer.Option(help="Generations to run.")] = None,
    evaluations: Annotated[
        int | None,
        typer.Option(help="A budget in stickle evaluations (instead of generations)."),
    ] = None,
    strategy: Annotated[
        StrategyName | None,
        typer.Option(help=f"Search strategy (default: {DEFAULT_STRATEGY})."),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the generator.")] = None,
    engine: Annotated[
        EngineName | None,
        typer.Option(help=f"Evaluation engine (default: {DEFAULT_ENGINE})."),
    ] = None,
    precision: Annotated[
        PrecisionName | None,
        typer.Option(help="Float type (default: the engine's)."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="Run folder (default: runs/BODY-WORLD-nsN-sSEED-TIME)."),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(help="Continue the run in this folder (or results file)."),
    ] = None,
    run_id: Annotated[
        str | None,
        typer.Option(
            help="With --resume: the run (id or a unique prefix) in a file "
            "holding several, such as a sweep's."
        ),
    ] = None,
    device: Device = None,
    rebuild_state: Annotated[
        bool,
        typer.Option(
            help="With --resume: rebuild an older CMA-ES checkpoint (a pickle, "
            "never loaded) from the run's stored scores."
        ),
    ] = False,
    set_: Assignments = None,
) -> None:
    """Run an experiment, storing each generation.

    The paper's GA by default, or another strategy; the options override the
    experiment file's keys, and --set any key."""
    from . import evolve as driver

    overrides = {
        "body": body,
        "world": world,
        "controller.ns": ns,
        "generations": generations,
        "evaluations": evaluations,
        "strategy": _value(strategy),
        "seed": seed,
        "engine": _value(engine),
        "precision": _value(precision),
    }
    given = {k: v for k, v in overrides.items() if v is not None}
    given.update(parse_assignments(set_ or [], "--set"))
    console = _console()
    try:
        if resume is not None:
            if given or config is not None or out is not None:
                raise StickleError(
                    "--resume continues a run with its stored configuration: "
                    "give no other option"
                )
            driver.resume(
                resume, console, device=device, run_id=run_id, rebuild=rebuild_state
            )
        else:
            if run_id is not None or rebuild_state:
                raise StickleError("--run-id and --rebuild-state go with --resume only")
            setup = load_experiment(config, given)
            out = out or driver.RUNS_DIR / driver.default_name(setup)
            try:
                driver.evolve(setup, out, console, device=device)
            except driver.RunFolderExists as e:
                raise StickleError(
                    f"{e.folder} already exists: continue it with `stickles evolve "
                    f"--resume {e.folder}` or choose another --out"
                ) from None
    except KeyboardInterrupt:
        again = f" --run-id {run_id}" if run_id is not None else ""
        console.print(
            f"interrupted: the finished generations are kept; continue "
            f"with `stickles evolve --resume {resume or out}{again}`",
            soft_wrap=True,
        )
        raise typer.Exit(130) from None


@config_app.command("show")
@with_verbosity
def config_show(
    experiment: Annotated[
        str | None,
        typer.Argument(help=EXPERIMENT_HELP, autocompletion=complete_experiment),
    ] = None,
    set_: Assignments = None,
) -> None:
    """Print the resolved experiment as TOML (an experiment file)."""
    _console().print(
        config_text(experiment, set_ or []), soft_wrap=True, markup=False, end=""
    )


def config_text(experiment: str | None, assignments: list[str]) -> str:
    """The experiment file (or the defaults) with `--set` KEY=VALUE applied,
    validated and its names resolved as `stickles evolve` would, and the
    engine's default precision filled in: TOML that `--config` reads back."""
    exp: Experiment = load_experiment(
        experiment, parse_assignments(assignments, "--set")
    ).experiment
    if exp.precision is None:
        precision = cast(Precision, default_precision(exp.engine))
        exp = dataclasses.replace(exp, precision=precision)
    return dumps(to_table(exp))


COMMANDS: list[tuple[typer.Typer, str | None, Callable[..., Any]]] = [
    (app, None, reading.show),
    (app, None, watching.replay),
    (app, None, watching.record),
    (app, None, reading.plot),
    (app, None, reading.export),
    (app, "compare-strategies", reading.compare_strategies),
    (app, None, checks.bench),
    (app, None, checks.verify),
    (app, None, checks.devices),
    (sweep_app, None, reading.status),
    (sweep_app, None, reading.serve),
    (sweep_app, None, reading.report),
]
for group, name, command in COMMANDS:
    group.command(name)(with_verbosity(command))
app.add_typer(sweep_app, name="sweep")
app.command()(with_verbosity(worker))
app.add_typer(config_app, name="config")


def error_line(message: str) -> None:
    """Print `error: message` in red on stderr, as one unwrapped line."""
    Console(stderr=True, highlight=False).print(
        Text(f"error: {message}", style="red"), soft_wrap=True
    )


def main(argv: list[str] | None = None) -> None:
    """The console script: run the app, turning a `StickleError` or a usage
    error (an unknown option, a value of the wrong type) into one red line on
    stderr and exit status 2."""
    try:
        code = app(args=argv, prog_name="stickles", standalone_mode=False)
    except StickleError as e:
        error_line(str(e))
        sys.exit(2)
    except OSError as e:  # a write the command did not expect to fail
        where = f"{e.filename}: " if e.filename else ""
        error_line(f"{where}{e.strerror or e}")
        sys.exit(2)
    except NoArgsIsHelpError as e:
        e.show()
        sys.exit(e.exit_code)
    except UsageError as e:
        where = e.ctx.command_path if e.ctx is not None else "stickles"
        error_line(f"{e.format_message()} (see `{where} --help`)")
        sys.exit(2)
    except ClickException as e:
        error_line(e.format_message())
        sys.exit(e.exit_code)
    except typer.Abort:
        sys.exit(130)
    sys.exit(code or 0)
