"""Replays of stored runs: re-simulate chosen generations with recording on.

A run that kept its populations replays any of its stickles; a sweep's run
keeps only each generation's best genome, so it replays those: one stickle a
generation, or every chosen generation's best side by side in one scene
(`together`: how the best crawl evolved).
"""

from collections.abc import Callable
from pathlib import Path

import numpy as np
from rich.console import Console

from .. import terminal
from ..config import Setup
from ..engines import Job, get_engine
from ..errors import StickleError
from ..limits import Work, check_work
from ..outputs import ANIMATION, PAGE, check_file, make_parents
from ..ranges import typed_whole
from ..results.store import Store, open_store
from .animation import EVERY, frame_indices, render_gif
from .elites import elite_scene
from .page import build_page
from .scene import Scene

DEFAULT_TOP = 8  # stickles a generation shows unless told otherwise
ANIMATION_SIZE = (640, 360)  # render_gif's default image size


def _range(part: str, last: int) -> list[int] | None:
    """'3-7' -> [3, ..., 7] within 0..last, else None."""
    lo, sep, hi = part.partition("-")
    a, b = typed_whole(lo), typed_whole(hi)
    if not sep or a is None or b is None:
        return None
    return list(range(a, b + 1)) if a <= b <= last else None


def parse_generations(spec: str, stats: list) -> list[int]:
    """'last', 'best', 'all' or a comma list of numbers and ranges such as
    '0,1,2,10-15,last' -> generation numbers, in order, without repeats.

    stats: the run's GenerationStats (finished generations, in order).
    """
    if not stats:
        raise StickleError("the run has no finished generation to replay")
    last = stats[-1].gen
    out: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        if part == "last":
            out.append(last)
        elif part == "best":
            out.append(max(stats, key=lambda g: g.best).gen)
        elif part == "all":
            out.extend(g.gen for g in stats)
        elif (number := typed_whole(part)) is not None and number <= last:
            out.append(number)
        elif (span := _range(part, last)) is not None:
            out.extend(span)
        else:
            raise StickleError(
                f"--generation {part!r}: give 'last', 'best', 'all' or numbers "
                f"0..{last} (or ranges such as 0-{last}) separated by commas"
            )
    return list(dict.fromkeys(out))


def _chosen(store: Store, run_id: str, gens: list[int], top: int | None):
    """Per generation: (genomes (k, n_dof, ns, 2), stored fitness (k,), their
    indices (k,)), the `top` best of the population where it was kept, else
    the generation's best alone."""
    if not store.has_populations(run_id):
        out = []
        for g in gens:
            genome, best, index = store.best_genome(run_id, g)
            out.append((genome[None], np.array([best]), np.array([index])))
        return out
    out = []
    for g in gens:
        genomes, fitness = store.population(run_id, g)
        order = np.argsort(-fitness, kind="stable")
        keep = order[:top] if top else order
        out.append((genomes[keep], fitness[keep], keep))
    return out


def _check(gen_label: str, got: np.ndarray, stored: np.ndarray) -> str | None:
    if np.array_equal(got, stored):
        return None
    worst = float(np.abs(got - stored).max())
    return (
        f"{gen_label}: re-simulated scores differ from the stored ones by up to "
        f"{worst:.3g} m (another engine, precision or device?)"
    )


def run_scenes(
    path: str | Path,
    generations: str = "last",
    top: int | None = DEFAULT_TOP,
    run_id: str | None = None,
    device: str | None = None,
    together: bool = False,
    lanes: bool = True,
    advance: Callable[[], None] | None = None,
    animation: bool = False,
) -> tuple[Setup, list[Scene], list[str]]:
    """Scenes of a stored run's generations, re-simulated on the run's engine.

    top: keep each generation's N best (None or 0: all); a run without
    populations has only each generation's best. together: one scene of each
    chosen generation's best stickle, its id the generation number. lanes:
    each stickle of a scene in its own lane (`Scene.in_lanes`). advance:
    called after each generation is simulated. animation: count an
    animation's images (render_gif's default size and frame step) in the
    memory check made before re-simulating. Returns the setup, the scenes
    and warnings (a re-simulated score that differs from the stored one).
    """
    with open_store(path) as store:
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        gens = parse_generations(generations, store.generations(info.run_id))
        chosen = _chosen(store, info.run_id, gens, 1 if together else top)
    exp = setup.experiment
    shown = sum(len(ids) for _, _, ids in chosen)
    body = setup.body
    batch = len(gens) if together else max(len(ids) for _, _, ids in chosen)
    work = Work(
        batch, setup.world.frames, exp.controller.ns, body.n_dof, body.n_vertices, shown
    )
    width, height = ANIMATION_SIZE
    images = (setup.world.frames // EVERY + 1) * width * height * 4
    check_work(work, f"replay of run {info.run_id}", images if animation else 0)
    engine = get_engine(exp.engine, exp.precision, device=device)
    if together:
        genomes = np.concatenate([c[0][:1] for c in chosen])
        stored = np.concatenate([c[1][:1] for c in chosen])
        job = Job(genomes, setup.body, setup.world, tuple(range(len(gens))))
        ev = engine.evaluate(job)
        if advance is not None:
            for _ in gens:
                advance()
        name = f"generations {gens[0]}..{gens[-1]}" if len(gens) > 1 else ""
        scene = Scene(
            f"{name or f'generation {gens[0]}'}: each one's best",
            ev.vertices,
            ev.fitness,
            ids=np.asarray(gens),
            id_prefix="gen ",
        )
        warning = _check("the best of each generation", ev.fitness, stored)
        scenes = [scene.in_lanes() if lanes else scene]
        return setup, scenes, [warning] if warning else []
    scenes, warnings = [], []
    for gen, (genomes, stored, ids) in zip(gens, chosen, strict=True):
        job = Job(genomes, setup.body, setup.world, tuple(range(len(ids))))
        ev = engine.evaluate(job)
        warning = _check(f"generation {gen}", ev.fitness, stored)
        if warning:
            warnings.append(warning)
        scene = Scene(
            f"generation {gen}", ev.vertices, ev.fitness, ids=ids, generation=gen
        )
        scenes.append(scene.in_lanes() if lanes else scene)
        if advance is not None:
            advance()
    return setup, scenes, warnings


def replay_run(
    path: str | Path,
    generations: str = "last",
    top: int | None = DEFAULT_TOP,
    out: str | Path | None = None,
    gif: str | Path | None = None,
    run_id: str | None = None,
    device: str | None = None,
    console: Console | None = None,
    follow: bool = False,
    together: bool = False,
    lanes: bool = True,
    force: bool = False,
    elites: list[str] | None = None,
) -> list[Path]:
    """`stickles replay`: write the HTML page (default RUN/replay.html) and,
    with `gif`, an animation of the first chosen scene (the camera on its best
    stickle with `follow`, else on the leading group). elites: a
    quality-diversity run's elites to replay side by side instead of
    generations (stickles.replay.elites). Both paths are checked
    before any work (stickles.outputs; force replaces files of another kind).
    Returns the files."""
    console = console or Console(quiet=True)
    folder = Path(path) if Path(path).is_dir() else Path(path).parent
    page = None
    if gif is None or out is not None:
        page = Path(out) if out is not None else folder / "replay.html"
        check_file(page, PAGE, "--out", force)
    if gif is not None:
        gif = check_file(gif, ANIMATION, "--gif", force)
    with terminal.progress(console) as progress:
        with open_store(path) as store:
            info = store.run(run_id)
            count = len(parse_generations(generations, store.generations(info.run_id)))
            several = len(store.runs()) > 1
        if elites:
            sim = progress.add_task("simulating elites", total=1)
            setup, scenes, warnings = elite_scene(
                path, elites, info.run_id, device, lanes
            )
            progress.advance(sim)
        else:
            sim = progress.add_task("simulating generations", total=count)
            setup, scenes, warnings = run_scenes(
                path,
                generations,
                top,
                info.run_id,
                device,
                together,
                lanes,
                lambda: progress.advance(sim),
                gif is not None,
            )
        for w in warnings:
            progress.console.print(f"[yellow]warning: {w}[/yellow]", soft_wrap=True)
        written = []
        if page is not None:
            make_parents(page)
            enc = progress.add_task("writing the page", total=len(scenes))
            name = folder.name if Path(path).is_dir() else Path(path).stem
            title = f"stickles replay: {name}"
            if several:
                title += f", run {info.run_id[:8]}"
            build_page(
                scenes,
                setup.world,
                setup.body,
                page,
                title=title,
                advance=lambda: progress.advance(enc),
            )
            written.append(page)
        if gif is not None:
            make_parents(gif, "--gif")
            scene = scenes[0]
            frames = len(frame_indices(scene.frames, EVERY))
            task = progress.add_task(f"drawing {Path(gif).name}", total=frames)
            best = scene.best_index() if follow else None
            written.append(
                render_gif(
                    scene,
                    setup.world,
                    setup.body,
                    gif,
                    follow=best,
                    advance=lambda: progress.advance(task),
                )
            )
    for f in written:
        console.print(f"wrote {f} ({f.stat().st_size / 1e6:.2f} MB)", soft_wrap=True)
    return written
