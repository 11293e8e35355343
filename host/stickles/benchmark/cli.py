"""The command line of checks and speed: `stickles bench`, `stickles verify`
and `stickles devices` (registered by stickles.cli). The bench's modules load
when a command runs, so that `stickles --help` stays quick."""

from pathlib import Path
from typing import Annotated

import typer

from ..cliopts import Device, PrecisionName
from ..errors import StickleError
from ..limits import check_frames
from ..outputs import FIGURE, REPORT, check_file
from ..ranges import CONTROLLER, check_option
from ..verbosity import console as make_console
from .common import ENGINES
from .engines import ALL, names_text

FLOAT64 = PrecisionName("float64")  # verify's default precision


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


def bench(
    batch: Annotated[
        str, typer.Option(help="Batch sizes, comma separated.")
    ] = "32,256,1024,4096,16384",
    frames: Annotated[int, typer.Option(help="Frames per evaluation.")] = 900,
    engines: Annotated[
        str,
        typer.Option(
            help=f"Comma separated: {names_text()}; '{ALL}' for every engine this "
            f"machine has. With '{ALL}' or the default, an engine this machine "
            "lacks is left out and listed, with why."
        ),
    ] = ",".join(ENGINES),
    devices: Annotated[
        str | None,
        typer.Option(
            help="Comma separated --device values that each opencl engine runs "
            f"on, side by side (e.g. pocl,intel); '{ALL}' for every platform here "
            "but the Oclgrind simulator (default: PYOPENCL_CTX, else PoCL's CPU "
            "device)."
        ),
    ] = None,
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
    from . import main, scaling_main, sweep_main

    check_option("--frames", frames)
    check_option("--repeat", repeat)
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
    if devices is not None and (sweep is not None or scaling is not None):
        raise StickleError(
            "--devices is for the throughput bench, not --sweep or --scaling"
        )
    if sweep is not None:
        names = [n.strip() for n in sweep.split(",") if n.strip()]
        if not names:
            raise StickleError(f"--sweep takes sweep names or files, got {sweep!r}")
        sweep_main(names, repeat, json)
        return
    if scaling is not None:
        scaling_main(engines.split(",")[0], body, ns, json_path=scaling)
        return
    main(
        _int_list(batch, "--batch"),
        frames,
        engines.split(","),
        repeat,
        ns,
        world,
        body,
        json,
        plot,
        devices=(devices or "").split(","),
    )


def verify(
    n: Annotated[int, typer.Option(help="Random stickles in all.")] = 1000,
    seed: Annotated[int, typer.Option(help="Seed of the genomes.")] = 0,
    precision: Annotated[PrecisionName, typer.Option(help="Float type.")] = FLOAT64,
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
    device: Device = None,
    vw: Annotated[
        int | None,
        typer.Option(
            help="The kernel's vector width, 1, 2, 4, 8 or 16 (default: the "
            "device's; every width builds other code)."
        ),
    ] = None,
) -> None:
    """Check the OpenCL kernel against the numpy reference.

    Every stickle's fitness must agree bit for bit.
    Exits 1 when fewer than all stickles are bit-identical.
    """
    from .verify import run_verify

    check_option("--n", n)
    if frames is not None:
        check_option("--frames", frames)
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
        console=make_console(),
        vw=vw,
    )
    raise typer.Exit(code)


def devices() -> None:
    """List OpenCL devices, and runtimes that cannot load.

    Each device as 'P:D', its name and its platform's (--device takes either,
    or a platform's short name); then a line for each OpenCL runtime this
    Python environment holds that cannot load, with why."""
    from ..engines import icd
    from ..engines.opencl import NO_PLATFORM, list_devices

    found = list_devices()
    if not found:
        raise StickleError(NO_PLATFORM)
    console = make_console()
    for spec, name in found:
        console.print(f"{spec}  {name}", soft_wrap=True)
    for problem in icd.problems():
        console.print(f"not loaded: {problem}", soft_wrap=True, highlight=False)
