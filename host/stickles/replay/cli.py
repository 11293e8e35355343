"""The command line of watching a stored run: `stickles replay` and `stickles
record` (registered by stickles.cli). The replay's modules load when a command
runs, so that `stickles --help` stays quick."""

from pathlib import Path
from typing import Annotated

import typer

from ..cliopts import QD_RUN, Device, Force, RunId, RunPath
from ..ranges import check_option
from ..verbosity import console as make_console


def replay(
    run: RunPath,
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
    run_id: RunId = None,
    follow: Annotated[
        bool, typer.Option(help="The animation's camera follows the best stickle.")
    ] = False,
    device: Device = None,
    force: Force = False,
    elite: Annotated[
        list[str] | None,
        typer.Option(
            help=f"{QD_RUN}'s elite instead: the filled cell nearest "
            "knees=0.3,arms=0, the row arms=0, or a cell index; repeatable, side "
            "by side."
        ),
    ] = None,
) -> None:
    """Re-simulate generations of a run into an HTML page.

    Or, with --elite, cells of a quality-diversity run's archive.
    The page is self-contained.
    A sweep's run keeps only each generation's best stickle: its replay shows
    those (with --together, side by side)."""
    from .from_run import replay_run

    check_option("--top", top)
    replay_run(
        run,
        generation,
        top,
        out,
        gif,
        run_id,
        device,
        make_console(),
        follow,
        together,
        lanes,
        force,
        elite,
    )


def record(
    run: RunPath,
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
    run_id: RunId = None,
    force: Force = False,
    device: Device = None,
) -> None:
    """Re-simulate one stickle into a trajectory (.npz)."""
    from .record import record_run

    data = record_run(run, generation, index, out, run_id, force, device)
    console = make_console()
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
