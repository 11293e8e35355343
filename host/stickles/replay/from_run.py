"""Replays of stored runs: re-simulate chosen generations with recording on."""

from pathlib import Path

import numpy as np
from rich.console import Console

from ..config import Setup
from ..engines import Job, get_engine
from ..errors import StickleError
from ..store import open_store
from .animation import render_gif
from .page import build_page
from .scene import Scene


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
) -> tuple[Setup, list[Scene], list[str]]:
    """Scenes of a stored run's generations, re-simulated on the run's engine.

    top: keep each generation's N best (all when None). Returns the setup, the
    scenes and warnings (a re-simulated score that differs from the stored one).
    """
    if top is not None and top < 1:
        raise StickleError(f"--top must be at least 1, got {top}")
    with open_store(path) as store:
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        gens = parse_generations(generations, store.generations(info.run_id))
        populations = [store.population(info.run_id, g) for g in gens]
    exp = setup.experiment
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
) -> list[Path]:
    """`stickles replay`: write the HTML page (default RUN/replay.html) and,
    with `gif`, an animation of the first chosen generation (the camera on its
    best stickle with `follow`). Returns the files."""
    console = console or Console()
    setup, scenes, warnings = run_scenes(path, generations, top, run_id, device)
    for w in warnings:
        console.print(f"[yellow]warning: {w}[/yellow]", soft_wrap=True)
    folder = Path(path) if Path(path).is_dir() else Path(path).parent
    written = []
    if gif is None or out is not None:
        page = Path(out) if out is not None else folder / "replay.html"
        build_page(
            scenes,
            setup.world,
            setup.body,
            page,
            title=f"stickles replay: {folder.name}",
        )
        written.append(page)
    if gif is not None:
        best = scenes[0].best_index() if follow else None
        written.append(render_gif(scenes[0], setup.world, setup.body, gif, follow=best))
    for f in written:
        console.print(f"wrote {f} ({f.stat().st_size / 1e6:.2f} MB)", soft_wrap=True)
    return written
