"""`stickles show`: a stored run (or the runs of a results file) in the terminal."""

import re
from pathlib import Path

from rich.console import Console

from ..config import Setup
from ..errors import StickleError
from ..figures.archive import archive_figure, save
from ..grid import Column, Grid, terminal_table
from ..labels import plural
from ..measures import atlas
from ..outputs import FIGURE, check_file
from ..results.provenance import lines as provenance_lines
from ..results.records import RunInfo
from ..results.store import Store, open_store
from ..strategies.registry import describe
from ..terminal import short_ids


def short_name(info: RunInfo) -> str:
    """A sweep run's name without the sweep's name and with its axis keys
    shortened to their last part ("paper/controller.ns=3,world=rotating/s0"
    -> "ns=3,world=rotating/s0"); another run's name as it is."""
    if info.sweep_id is None or "/" not in info.name:
        return info.name
    cell = info.name.split("/", 1)[1]
    return re.sub(r"[\w-]+\.(?=[\w-]+=)", "", cell)


def _runs_grid(store: Store, runs: list[RunInfo], damaged: list[str]) -> Grid:
    """The runs as a table; a damaged run's row says so, and its error goes
    to `damaged`."""
    short = short_ids([r.run_id for r in runs])
    sweeps = short_ids({r.sweep_id for r in runs if r.sweep_id})
    columns = (
        Column("run id", "left", key=True),
        Column("sweep", "left", drop=3),
        Column("name", "left", key=True),
        Column("status", "left", drop=4),
        Column("seed", drop=1),
        Column("generations", short="gens", drop=2),
        Column("best"),
    )
    rows = []
    for r in runs:
        try:
            gens = store.generations(r.run_id)
            status = r.status
        except StickleError as e:
            damaged.append(str(e))
            gens, status = [], "damaged"
        best = max((g.best for g in gens), default=None)
        rows.append(
            [
                short[r.run_id],
                sweeps.get(r.sweep_id or "", ""),
                short_name(r),
                status,
                str(r.seed),
                str(len(gens)),
                "" if best is None else f"{best:.3f}",
            ]
        )
    return Grid(
        columns,
        rows,
        f"{store.path}: {plural(len(runs), 'run')}",
        note="--run-id takes any unique prefix of a run id",
    )


def _generations_grid(store: Store, info: RunInfo) -> Grid:
    columns = (
        Column("gen", key=True),
        Column("best"),
        Column("mean"),
        Column("median"),
        Column("worst", drop=2),
        Column("best index", short="index", drop=1),
        Column("eval ms", drop=3),
        Column("host ms", drop=4),
    )
    rows = [
        [
            str(g.gen),
            f"{g.best:.3f}",
            f"{g.mean:.3f}",
            f"{g.median:.3f}",
            f"{g.worst:.3f}",
            str(g.best_index),
            f"{1e3 * g.eval_seconds:.1f}",
            f"{1e3 * g.host_seconds:.1f}",
        ]
        for g in store.generations(info.run_id)
    ]
    return Grid(columns, rows, "best by generation (m travelled in +x)")


def _strategy(exp) -> str:
    """The run's strategy and its numbers, and its budget if it has one."""
    budget = "" if exp.evaluations is None else f", budget {exp.evaluations} stickles"
    return describe(exp) + budget


def archive_lines(store: Store, info: RunInfo, setup: Setup) -> list[str]:
    """A quality-diversity run's archive: cells, QD score, and the furthest
    elite of each gait family (stickles.measures.atlas)."""
    qd = setup.experiment.qd
    elites = atlas.run_archive(store, info.run_id, setup)
    spent, coverage, score = atlas.run_progress(store, info.run_id, setup)
    if not len(spent):
        return ["archive: empty (no generation finished)"]
    out = [
        f"archive: {len(elites)} of {qd.cells} cells ({100 * coverage[-1]:.1f}%), "
        f"QD score {score[-1]:.1f} m after {spent[-1]} evaluations"
    ]
    for name, best in atlas.family_bests(elites).items():
        if best is None:
            out.append(f"  {name}: none")
            continue
        i = best.index
        shares = ", ".join(
            f"{g} {elites.shares[i, j]:.3f}"
            for j, g in enumerate(atlas.GROUPS)
            if elites.shares[i, j] > 0
        )
        out.append(
            f"  {name}: {best.count} cells, best {best.distance:.3f} m "
            f"(cell {elites.cells[i]}, generation {elites.gens[i]}; {shares})"
        )
    return out


def write_heatmap(store: Store, info: RunInfo, setup: Setup, path: Path) -> Path:
    """The run's archive heatmap, its gait families' best marked."""
    qd = setup.experiment.qd
    elites = atlas.run_archive(store, info.run_id, setup)
    fig = archive_figure(
        atlas.grid(elites, qd),
        (qd.x_min, qd.x_max),
        (qd.y_min, qd.y_max),
        qd.descriptors,
        atlas.marks(elites, qd),
        f"{setup.experiment.strategy}, {setup.world.name}: {len(elites)} of "
        f"{qd.cells} cells",
    )
    return save(fig, path)


def _provenance(store: Store, info: RunInfo, n: int) -> list[str]:
    """What produced the run, session by session (generations FROM-TO: ...
    where it was resumed), or that its file predates provenance."""
    sessions = store.provenance(info.run_id)
    if not sessions:
        return ["provenance: not recorded (stored by a stickles that did not)"]
    out = []
    for i, (start, prov) in enumerate(sessions):
        if len(sessions) > 1:
            end = sessions[i + 1][0] - 1 if i + 1 < len(sessions) else n - 1
            out.append(f"generations {start}-{end}:")
        out += provenance_lines(prov)
    return out


def show_run(
    path: str | Path,
    run_id: str | None = None,
    console: Console | None = None,
    heatmap: str | Path | None = None,
) -> None:
    """Print a run's configuration, status and generations (and a
    quality-diversity run's archive); for a file with several runs and no
    run_id, a table of its runs. heatmap: where to write a
    quality-diversity run's archive heatmap (PNG)."""
    console = console or Console()
    if heatmap is not None:
        heatmap = check_file(heatmap, FIGURE, "--heatmap")
    with open_store(path) as store:
        runs = store.runs()
        if heatmap is not None and run_id is None and len(runs) != 1:
            raise StickleError(
                f"--heatmap: {store.path} holds {len(runs)} runs: give --run-id, "
                f"one of its quality-diversity runs (`stickles show {store.path}` "
                "lists them)"
            )
        if run_id is None and len(runs) != 1:
            damaged: list[str] = []
            console.print(
                terminal_table(_runs_grid(store, runs, damaged), console.width)
            )
            if damaged:
                more = f" (and {len(damaged) - 1} more)" if len(damaged) > 1 else ""
                raise StickleError(damaged[0] + more)
            return
        info = store.run(run_id)
        setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
        exp = setup.experiment
        n = len(store.generations(info.run_id))
        console.print(
            f"[bold]{info.name}[/bold]  run {info.run_id}  "
            f"status {info.status}  ({n} of {exp.total_generations} "
            f"generations)",
            soft_wrap=True,
        )
        console.print(
            f"body {setup.body.name}, world {setup.world.name} "
            f"({setup.world.frames} frames), NS={exp.controller.ns}, "
            f"seed {exp.seed}, {_strategy(exp)}",
            soft_wrap=True,
        )
        console.print(
            f"engine {info.engine} ({info.precision}) on {info.host}; "
            f"eval {info.kernel_seconds:.2f} s, host "
            f"{info.host_seconds:.2f} s; created {info.created}, "
            f"updated {info.updated}",
            soft_wrap=True,
        )
        for line in _provenance(store, info, n):
            console.print(line, soft_wrap=True, markup=False)
        if n:
            console.print(terminal_table(_generations_grid(store, info), console.width))
            gen, index, best, _ = store.best(info.run_id)
            console.print(
                f"best {best:.4f} m: generation {gen}, stickle {index}", soft_wrap=True
            )
        if atlas.is_qd(setup):
            for line in archive_lines(store, info, setup):
                console.print(line, soft_wrap=True, markup=False)
        if heatmap is not None:
            if not atlas.is_qd(setup):
                raise StickleError(
                    f"--heatmap: run {info.run_id} is a {exp.strategy} run, which "
                    f"keeps no archive (strategies that do: "
                    f"{', '.join(atlas.QD_STRATEGIES)})"
                )
            console.print(
                f"wrote {write_heatmap(store, info, setup, heatmap)}", soft_wrap=True
            )
