"""Replays of stored runs: re-simulate chosen generations with recording on."""

from pathlib import Path

import numpy as np
from rich.console import Console

from ..budget import Work, check_work
from ..config import Setup
from ..engines import Job, get_engine
from ..errors import StickleError
from ..outputs import ANIMATION, PAGE, check_file, make_parents
from ..store import open_store
from .animation import render_gif
from .page import build_page
from .scene import Scene

ANIMATION_SIZE = (640, 360)  # render_gif's defaults: image size, frame step
ANIMATION_EVERY = 3


def parse_generations(spec: str, stats: list) -> list[int]:
    """'last', 'best' or a comma list such as '0,1,2,35' -> generation numbers.

    stats: the run's GenerationStats (finished generations, in order).
    """
    if not stats:
        raise StickleError("the run has no finished generation to replay")
    last = stats[-1].gen
    out = []
    for part in spec.split(","):
        part = part.strip()
        if part == "last":
            out.append(last)
        elif part == "best":
            out.append(max(stats, key=lambda g: g.best).gen)
        elif part.isdigit() and int(part) <= last:
            out.append(int(part))
        else:
            raise StickleError(
                f"--generation {part!r}: give 'last', 'best' or numbers 0..{last} "
                "separated by commas"
            )
    return list(dict.fromkeys(out))


def run_scenes(
    path: str | Path,
    generations: str = "last",
    top: int | None = None,
    run_id: str | None = None,
    device: str | None = None,
    animation: bool = False,
) -> tuple[Setup, list[Scene], list[str]]:
    """Scenes of a stored run's generations, re-simulated on the run's engine.

    top: keep each generation's N best (all when None). animation: count an
    animation's images (render_gif's default size and frame step) in the
    memory check made before re-simulating. Returns the setup, the scenes
    and warnings (a re-simulated score that differs from the stored one).
    """
    if top is not None and top < 1:
        raise StickleError(f"--top must be at least 1, got {top}")
    with open_store(path) as store:
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        gens = parse_generations(generations, store.generations(info.run_id))
        populations = [store.population(info.run_id, g) for g in gens]
    exp = setup.experiment
    shown = sum(len(f) if top is None else min(top, len(f)) for _, f in populations)
    body = setup.body
    work = Work(max(len(f) for _, f in populations), setup.world.frames,
                exp.controller.ns, body.n_dof, body.n_vertices, shown)
    width, height = ANIMATION_SIZE
    images = (setup.world.frames // ANIMATION_EVERY + 1) * width * height * 4
    check_work(work, f"replay of run {info.run_id}", images if animation else 0)
    engine = get_engine(exp.engine, exp.precision, device=device)
    scenes, warnings = [], []
    for gen, (genomes, fitness) in zip(gens, populations, strict=True):
        order = np.argsort(-fitness, kind="stable")
        keep = order[:top] if top is not None else np.arange(len(fitness))
        job = Job(genomes[keep], setup.body, setup.world, tuple(range(len(keep))))
        ev = engine.evaluate(job)
        if not np.array_equal(ev.fitness, fitness[keep]):
            worst = float(np.abs(ev.fitness - fitness[keep]).max())
            warnings.append(
                f"generation {gen}: re-simulated scores differ from the stored ones "
                f"by up to {worst:.3g} m (another engine, precision or device?)"
            )
        scenes.append(
            Scene(f"generation {gen}", ev.vertices, ev.fitness, ids=np.asarray(keep))
        )
    return setup, scenes, warnings


def replay_run(
    path: str | Path,
    generations: str = "last",
    top: int | None = None,
    out: str | Path | None = None,
    gif: str | Path | None = None,
    run_id: str | None = None,
    device: str | None = None,
    console: Console | None = None,
    follow: bool = False,
    force: bool = False,
) -> list[Path]:
    """`stickles replay`: write the HTML page (default RUN/replay.html) and,
    with `gif`, an animation of the first chosen generation (the camera on its
    best stickle with `follow`). Both paths are checked before any work
    (stickles.outputs; force replaces files of another kind). Returns the
    files."""
    console = console or Console()
    folder = Path(path) if Path(path).is_dir() else Path(path).parent
    page = None
    if gif is None or out is not None:
        page = Path(out) if out is not None else folder / "replay.html"
        check_file(page, PAGE, "--out", force)
    if gif is not None:
        gif = check_file(gif, ANIMATION, "--gif", force)
    setup, scenes, warnings = run_scenes(
        path, generations, top, run_id, device, gif is not None
    )
    for w in warnings:
        console.print(f"[yellow]warning: {w}[/yellow]", soft_wrap=True)
    written = []
    if page is not None:
        make_parents(page)
        build_page(
            scenes,
            setup.world,
            setup.body,
            page,
            title=f"stickles replay: {folder.name}",
        )
        written.append(page)
    if gif is not None:
        make_parents(gif, "--gif")
        best = scenes[0].best_index() if follow else None
        written.append(render_gif(scenes[0], setup.world, setup.body, gif, follow=best))
    for f in written:
        console.print(f"wrote {f} ({f.stat().st_size / 1e6:.2f} MB)", soft_wrap=True)
    return written
