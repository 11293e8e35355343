"""The `stickles` command line: evolve, show, replay, record, plot; sweeps
(`stickles sweep run|status|report`, `compare-strategies`, `worker`); verify,
bench, devices; `stickles config show`.

Shell completion: `stickles --install-completion`. `-q` prints errors only,
`-v`/`-vv` the library's log (stickles.verbosity).

Every `StickleError` (a bad config, an unknown engine, a missing run folder)
ends the command with one red line `error: ...` on stderr and exit status 2.
"""

import dataclasses
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, cast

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
from .config import Experiment, Precision, load_experiment
from .engines import default_precision
from .errors import StickleError
from .limits import check_frames, check_results
from .outputs import FIGURE, REPORT, check_file
from .ranges import CONTROLLER
from .report.cli import report as sweep_report_command
from .report.cli import serve as sweep_serve_command
from .report.cli import status as sweep_status_command
from .results.provenance import package_version
from .sweep.cli import sweep_app, worker
from .tomlio import dumps, parse_assignments, to_table
from .verbosity import console as _console
from .verbosity import set_verbosity

app = typer.Typer(
    no_args_is_help=True,
    help="Evolve crawling stick figures in Stickleworld.",
)
config_app = typer.Typer(
    no_args_is_help=True, help="The experiment a command would run, as TOML."
)
sweep_app.command("status")(sweep_status_command)
sweep_app.command("serve")(sweep_serve_command)
sweep_app.command("report")(sweep_report_command)

RUNS, SWEEPS, CHECKS = "Runs", "Sweeps", "Checks and speed"


class EngineName(StrEnum):
    """The evaluation engines (stickles.engines.ENGINES)."""

    opencl = "opencl"
    numpy = "numpy"


class PrecisionName(StrEnum):
    """The engines' float types."""

    float32 = "float32"
    float64 = "float64"


class StrategyName(StrEnum):
    """The search strategies (stickles.strategies)."""

    paper = "paper"
    cma_es = "cma-es"
    openai_es = "openai-es"
    map_elites = "map-elites"
    cma_me = "cma-me"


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
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Print errors only.")
    ] = False,
    verbose: Annotated[
        int,
        typer.Option("--verbose", "-v", count=True, help="Also the log (-vv: debug)."),
    ] = 0,
) -> None:
    """Evolve crawling stick figures in Stickleworld."""
    if quiet and verbose:
        raise StickleError("--quiet and --verbose contradict each other")
    set_verbosity(-1 if quiet else verbose)


SET_HELP = (
    "KEY=VALUE: any experiment key, dotted (ga.mutation=0.2, "
    "cma_es.sigma0=0.3); repeatable; see `stickles config show`."
)


@app.command(rich_help_panel=RUNS)
def evolve(
    config: Annotated[
        str | None,
        typer.Option(
            help="Experiment file or shipped name (default: the paper's numbers)."
        ),
    ] = None,
    body: Annotated[str | None, typer.Option(help="Body name or .toml file.")] = None,
    world: Annotated[str | None, typer.Option(help="World name or .toml file.")] = None,
    ns: Annotated[int | None, typer.Option(help="Sines per joint (NS).")] = None,
    generations: Annotated[int | None, typer.Option(help="Generations to run.")] = None,
    evaluations: Annotated[
        int | None,
        typer.Option(help="A budget in stickle evaluations (instead of generations)."),
    ] = None,
    strategy: Annotated[
        StrategyName | None, typer.Option(help="Search strategy (default: paper).")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the generator.")] = None,
    engine: Annotated[
        EngineName | None, typer.Option(help="Evaluation engine (default: opencl).")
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
    device: Annotated[
        str | None,
        typer.Option(
            help="OpenCL device, 'P:D' or a name substring (see `stickles devices`; "
            "default: PYOPENCL_CTX, else PoCL's CPU device)."
        ),
    ] = None,
    rebuild_state: Annotated[
        bool,
        typer.Option(
            help="With --resume: rebuild an older CMA-ES checkpoint (a pickle, "
            "never loaded) from the run's stored scores."
        ),
    ] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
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


@app.command(rich_help_panel=RUNS)
def show(
    run: Annotated[Path, typer.Argument(help="Run folder (or results file).")],
    run_id: Annotated[
        str | None,
        typer.Option(
            help="Run id or a unique prefix, for a file holding several runs."
        ),
    ] = None,
    heatmap: Annotated[
        Path | None,
        typer.Option(
            help="A map-elites or cma-me run: write its archive heatmap (PNG)."
        ),
    ] = None,
) -> None:
    """Summarise a stored run, its generations and any archive."""
    from .report.show import show_run

    show_run(run, run_id, _console(), heatmap)


@app.command(rich_help_panel=RUNS)
def replay(
    run: Annotated[Path, typer.Argument(help="Run folder (or results file).")],
    generation: Annotated[
        str,
        typer.Option(
            help="'last', 'best' (the generation of the best score), 'all', or "
            "numbers and ranges such as 0,1,2,10-15."
        ),
    ] = "last",
    top: Annotated[
        int, typer.Option(help="Each generation's N best stickles (0: all of them).")
    ] = 8,
    together: Annotated[
        bool,
        typer.Option(
            help="The chosen generations' best stickles side by side in one scene: "
            "how the best crawl evolved."
        ),
    ] = False,
    lanes: Annotated[
        bool,
        typer.Option(
            help="Each stickle in its own lane, 1.2 m apart across the floor "
            "(--no-lanes: all from the shared origin)."
        ),
    ] = True,
    out: Annotated[
        Path | None, typer.Option(help="The HTML page (default: RUN/replay.html).")
    ] = None,
    gif: Annotated[
        Path | None,
        typer.Option(
            help="Also (or only, without --out) an animation: .gif, or .mp4 with "
            "imageio-ffmpeg."
        ),
    ] = None,
    run_id: Annotated[
        str | None,
        typer.Option(
            help="Run id or a unique prefix, for a file holding several runs."
        ),
    ] = None,
    follow: Annotated[
        bool, typer.Option(help="The animation's camera follows the best stickle.")
    ] = False,
    device: Annotated[str | None, typer.Option(help="OpenCL device.")] = None,
    force: Annotated[
        bool, typer.Option(help="Replace an existing --out or --gif of another kind.")
    ] = False,
    elite: Annotated[
        list[str] | None,
        typer.Option(
            help="A map-elites or cma-me run's elite instead: the filled cell "
            "nearest knees=0.3,arms=0, the row arms=0, or a cell index; "
            "repeatable, side by side."
        ),
    ] = None,
) -> None:
    """Re-simulate generations of a run into an HTML page.

    Or, with --elite, cells of a quality-diversity run's archive.
    The page is self-contained.
    A sweep's run keeps only each generation's best stickle: its replay shows
    those (with --together, side by side)."""
    from .replay.from_run import replay_run

    replay_run(
        run,
        generation,
        top,
        out,
        gif,
        run_id,
        device,
        _console(),
        follow,
        together,
        lanes,
        force,
        elite,
    )


@app.command(rich_help_panel=RUNS)
def record(
    run: Annotated[Path, typer.Argument(help="Run folder (or results file).")],
    generation: Annotated[
        str,
        typer.Option(
            help="Generation number, 'last' or 'best' (that of the best score)."
        ),
    ],
    index: Annotated[
        str, typer.Option(help="Stickle index in the generation, or 'best'.")
    ],
    out: Annotated[Path, typer.Option(help="Output .npz file.")],
    run_id: Annotated[
        str | None,
        typer.Option(
            help="Run id or a unique prefix, for a file holding several runs."
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option(help="Replace an existing --out that is not a .npz.")
    ] = False,
) -> None:
    """Re-simulate one stickle into a trajectory (.npz)."""
    from .replay.record import record_run

    data = record_run(run, generation, index, out, run_id, force)
    console = _console()
    frames = data["vertices"].shape[0]
    console.print(
        f"wrote {out}: {frames} frames, fitness {data['fitness']:.6f}", soft_wrap=True
    )
    if data["fitness"] != data["stored_fitness"]:
        console.print(
            f"[yellow]warning: the stored fitness was "
            f"{data['stored_fitness']:.6f}[/yellow]",
            soft_wrap=True,
        )


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _default_plot(first: Path) -> Path:
    """Where `plot` writes without --out: into the first run folder, or
    beside the first results file."""
    if first.is_dir():
        return first / "figure7.png"
    return first.with_name(f"{first.stem}-figure7.png")


@app.command(rich_help_panel=RUNS)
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
    force: Annotated[
        bool, typer.Option(help="Replace an existing --out that is not a figure.")
    ] = False,
    x: Annotated[
        str,
        typer.Option(
            "--x", help="generation, or evaluations (stickles evaluated so far)."
        ),
    ] = "generation",
) -> None:
    """Best score by generation of many runs (Figure 7).

    Runs are labelled by what differs in their configurations; runs that
    differ only by seed are drawn as their mean with the spread shaded. A
    sweep's file alone is faceted as in `stickles sweep report`."""
    from .report.plot import plot_runs

    check_results(runs, "plot")
    path, labels = plot_runs(list(runs), out or _default_plot(runs[0]), force, x)
    lines = list(dict.fromkeys(labels))
    console = _console()
    shown = "; ".join(lines[:8]) + (
        f"; ... {len(lines) - 8} more" if len(lines) > 8 else ""
    )
    console.print(
        f"wrote {path}: {_plural(len(labels), 'run')} as "
        f"{_plural(len(lines), 'line')} ({shown})",
        soft_wrap=True,
    )


@app.command(rich_help_panel=RUNS)
def export(
    db: Annotated[
        Path,
        typer.Argument(
            help="A results file: a sweep's, or a run's run.db (or its folder)."
        ),
    ],
    table: Annotated[str, typer.Option(help="runs, generations or cells (a sweep's).")],
    out: Annotated[Path, typer.Option(help="The file to write, .csv or .parquet.")],
    sweep: Annotated[
        str | None, typer.Option(help="The sweep's name, for a file holding several.")
    ] = None,
    force: Annotated[
        bool, typer.Option(help="Replace an existing --out that is not a table.")
    ] = False,
) -> None:
    """Write one table of a results file, as it stands."""
    from .report.export import export_table
    from .results.store import store_path

    path, rows = export_table(store_path(db), table, out, sweep, force)
    _console().print(f"wrote {path}: {_plural(rows, 'row')} of {table}", soft_wrap=True)


@app.command("compare-strategies", rich_help_panel=SWEEPS)
def compare_strategies(
    db: Annotated[Path, typer.Argument(help="A sweep's results file.")],
    axis: Annotated[str, typer.Option(help="The axis to compare.")] = "strategy",
    sweep: Annotated[
        str | None, typer.Option(help="The sweep's name, for a file holding several.")
    ] = None,
    replay: Annotated[
        Path | None,
        typer.Option(
            help="Also run each value's best run alone into this folder and replay "
            "its last best stickle."
        ),
    ] = None,
) -> None:
    """Compare a sweep's strategies (or an axis) as Markdown.

    Final bests per cell with 95% intervals, Welch tests (Holm-adjusted)
    between the axis's values, and the gait of each value's best run."""
    from .report.compare import best_runs, compare, markdown, replay_best

    console = _console()
    check_results([db], f"compare-strategies {db}")
    comparison = compare(db, axis, sweep)
    best = best_runs(db, comparison)
    console.print(markdown(comparison, best), soft_wrap=True, markup=False)
    if replay is not None:
        for page in replay_best(best, replay, Console(quiet=True)):
            console.print(f"wrote {page}", soft_wrap=True)


def _int_list(text: str, option: str) -> list[int]:
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise StickleError(
            f"{option} takes integers separated by commas, got {text!r}"
        ) from None
    if not values or min(values) < 1:
        raise StickleError(f"{option} takes positive integers, got {text!r}")
    return values


@app.command(rich_help_panel=CHECKS)
def bench(
    batch: Annotated[
        str, typer.Option(help="Batch sizes, comma separated.")
    ] = "32,256,1024,4096,16384",
    frames: Annotated[int, typer.Option(help="Frames per evaluation.")] = 900,
    engines: Annotated[
        str,
        typer.Option(
            help="Comma separated: opencl-f32, opencl-f64, numpy, numpy-f32, and the "
            "CPU peers numba, numba-vec, jax, each also -f32, and taichi-fast, "
            "taichi-f32-fast (pip install './bench/peers[all]' in a checkout); "
            "add -fast to an opencl or peer name for its full-speed build (fast "
            "math, not bit-identical); 'all' for every engine this machine has. "
            "With 'all' or the default, an engine this machine lacks is left "
            "out and listed, with why."
        ),
    ] = "opencl-f32,opencl-f64,numpy,numba",
    repeat: Annotated[int, typer.Option(help="Timed runs per figure.")] = 5,
    ns: Annotated[int, typer.Option(help="Sines per joint.")] = 3,
    world: Annotated[str, typer.Option(help="World name or file.")] = "rotating",
    body: Annotated[str, typer.Option(help="Body name or file.")] = "stickle",
    json: Annotated[Path | None, typer.Option(help="Write the report here.")] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Throughput against batch size (PNG).")
    ] = None,
    scaling: Annotated[
        Path | None,
        typer.Option(
            help="Instead: cost against batch, frames, NS and contacts, and host "
            "overhead, as JSON here."
        ),
    ] = None,
    sweep: Annotated[
        str | None,
        typer.Option(
            help="Instead: sweeps start to end (names or files, comma separated, "
            "e.g. paper,scaled): wall time, runs per hour, kernel and host "
            "shares."
        ),
    ] = None,
) -> None:
    """Throughput of the engines side by side.

    In stickle-frames per second (batch x frames / seconds)."""
    from . import benchmark

    if frames < 1 or repeat < 1 or ns < 1:
        raise StickleError("--frames, --repeat and --ns must be at least 1")
    check_frames(frames, "--frames")
    too_many = CONTROLLER["ns"].problem(ns)
    if too_many is not None:
        raise StickleError(f"--ns {too_many}")
    for option, path, kinds in (
        ("--json", json, REPORT),
        ("--plot", plot, FIGURE),
        ("--scaling", scaling, REPORT),
    ):
        if path is not None:
            check_file(path, kinds, option)
    if sweep is not None:
        names = [n.strip() for n in sweep.split(",") if n.strip()]
        if not names:
            raise StickleError(f"--sweep takes sweep names or files, got {sweep!r}")
        benchmark.sweep_main(names, repeat, json)
        return
    if scaling is not None:
        benchmark.scaling_main(engines.split(",")[0], body, ns, json_path=scaling)
        return
    benchmark.main(
        _int_list(batch, "--batch"),
        frames,
        engines.split(","),
        repeat,
        ns,
        world,
        body,
        json,
        plot,
    )


@app.command(rich_help_panel=CHECKS)
def verify(
    n: Annotated[int, typer.Option(help="Random stickles in all.")] = 1000,
    seed: Annotated[int, typer.Option(help="Seed of the genomes.")] = 0,
    precision: Annotated[
        PrecisionName, typer.Option(help="Float type.")
    ] = PrecisionName.float64,
    body: Annotated[
        list[str] | None,
        typer.Option(help="Body name or file (repeat; default: every shipped body)."),
    ] = None,
    world: Annotated[
        list[str] | None,
        typer.Option(help="World name or file (repeat; default: every shipped world)."),
    ] = None,
    ns: Annotated[
        list[int] | None, typer.Option(help="NS values (repeat; default: 2, 3, 15).")
    ] = None,
    frames: Annotated[
        int | None, typer.Option(help="Shorten each world to this many frames.")
    ] = None,
    device: Annotated[str | None, typer.Option(help="OpenCL device.")] = None,
) -> None:
    """Check the OpenCL kernel against the numpy reference.

    Every stickle's fitness must agree bit for bit.
    Exits 1 when fewer than all stickles are bit-identical.
    """
    from .benchmark.verify import run_verify

    if n < 1:
        raise StickleError(f"--n must be at least 1, got {n}")
    if frames is not None and frames < 1:
        raise StickleError(f"--frames must be at least 1, got {frames}")
    if frames is not None:
        check_frames(frames, "--frames")
    code = run_verify(
        n=n,
        seed=seed,
        precision=precision.value,
        bodies=tuple(body or ()),
        worlds=tuple(world or ()),
        ns=tuple(ns or ()),
        frames=frames,
        device=device,
        console=_console(),
    )
    raise typer.Exit(code)


@app.command(rich_help_panel=CHECKS)
def devices() -> None:
    """List the OpenCL devices (for --device 'P:D')."""
    from .engines.opencl import NO_PLATFORM, list_devices

    found = list_devices()
    if not found:
        raise StickleError(NO_PLATFORM)
    console = _console()
    for spec, name in found:
        console.print(f"{spec}  {name}", soft_wrap=True)


@config_app.command("show")
def config_show(
    experiment: Annotated[
        str | None,
        typer.Argument(
            help="Experiment file or shipped name (default: the paper's numbers)."
        ),
    ] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help=SET_HELP)] = None,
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


app.add_typer(sweep_app, name="sweep", rich_help_panel=SWEEPS)
app.command(rich_help_panel=SWEEPS)(worker)
app.add_typer(config_app, name="config", rich_help_panel="Configuration")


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
