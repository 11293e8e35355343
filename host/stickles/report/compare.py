"""`stickles compare-strategies`: a sweep's values of one axis (its strategies,
by default) compared cell by cell, and what the best crawl of each looks like.

For every cell of the other axes and every value of the compared axis: the
final best (the best score of a run's last generation, as the sweep report
has it) as the mean over seeds with a 95% Student t interval
(stickles.stats), and for every pair of values a two-sided claim that they
differ: one family over all the sweep's pairs and cells, evaluated by
stickles.claims.verdicts.differences (Welch's t-test, Holm-adjusted).

Gait of a value's best run (the highest final best over all its runs): its
last generation's best stickle re-simulated with recording on, the share of
ground contacts (vertex-frames in contact) made by the hands, the knees and
the feet (the vertex groups of stickles.measures.gait) and the rest, and the
pelvis's movement each frame (median and maximum, mm).
"""

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..claims.verdicts import differences
from ..config import Setup
from ..engines import evaluate
from ..errors import StickleError
from ..evolve import evolve
from ..grid import Grid, text_columns
from ..grid import markdown as grid_markdown
from ..labels import cell_label, plural
from ..measures.gait import group_masks
from ..replay.from_run import replay_run
from ..results.store import open_store
from ..results.sweeps import done_runs
from ..stats import Interval, interval
from ..sweep.store import one_sweep
from .cells import fmt_interval

GROUPS = ("hands", "knees", "feet")  # body parts of stickles.measures.gait
PELVIS = 0  # vertex 0: the root bone's start (docs/physics.md §1)


@dataclass(frozen=True)
class Summary(Interval):
    """One value of the compared axis in one cell: n seeds' final bests."""

    finals: tuple[float, ...]


@dataclass(frozen=True)
class Test:
    """The two-sided claim that value a differs from b in one cell
    (difference of means a - b; Welch's p, and Holm's over the family)."""

    cell: str
    a: Any
    b: Any
    difference: float
    p: float
    p_holm: float


@dataclass(frozen=True)
class Comparison:
    """A sweep's values of one axis compared: `cells` maps a cell label to
    {value: Summary}; `tests` every pair's test; `runs` the finished runs."""

    record: Any
    axis: str
    values: tuple
    cells: dict[str, dict[Any, Summary]]
    tests: list[Test]
    runs: list


def _summary(finals: list[float]) -> Summary:
    i = interval(finals)
    return Summary(i.n, i.mean, i.low, i.high, tuple(finals))


def compare(
    db: str | Path, axis: str = "strategy", name: str | None = None
) -> Comparison:
    """The comparison of the sweep in `db`: every pair of the axis's values
    is tested in every cell where both have two or more runs."""
    with open_store(db) as store:
        record = one_sweep(store, name)
        runs = done_runs(store, record.sweep_id)
    axes = dict(record.spec.axes)
    if axis not in axes:
        raise StickleError(
            f"sweep {record.name!r} has no axis {axis!r} (its axes: "
            f"{', '.join(axes) or 'none'})"
        )
    values = axes[axis]
    table: dict[str, dict[Any, list[float]]] = {}
    for r in runs:
        rest = {k: v for k, v in r.cell.items() if k != axis}
        table.setdefault(cell_label(rest), {}).setdefault(r.cell[axis], []).append(
            float(r.best[-1])
        )
    cells = {c: {v: _summary(f) for v, f in by.items()} for c, by in table.items()}
    pairs = [
        (cell, a, b)
        for cell, by in table.items()
        for a, b in itertools.combinations(values, 2)
        if len(by.get(a, ())) > 1 and len(by.get(b, ())) > 1
    ]
    family = differences([(table[c][a], table[c][b]) for c, a, b in pairs])
    tests = [
        Test(c, a, b, float(np.mean(table[c][a]) - np.mean(table[c][b])), d.p, d.p_holm)
        for (c, a, b), d in zip(pairs, family, strict=True)
    ]
    return Comparison(record, axis, values, cells, tests, runs)


def gait(setup: Setup, genome: np.ndarray) -> dict[str, float]:
    """Gait statistics of one genome (n_dof, ns, 2) re-simulated in its run's
    setup (engine and precision included): fitness, contact shares, pelvis."""
    exp = setup.experiment
    ev = evaluate(
        genome[None], setup.body, setup.world, exp.engine, exp.precision, record=(0,)
    )
    if ev.contacts is None or ev.vertices is None:
        raise ValueError(f"engine {exp.engine!r} kept no trajectory of stickle 0")
    contacts, vertices = ev.contacts[0], ev.vertices[0]
    masks = group_masks(setup.body)
    total = max(int(contacts.sum()), 1)
    out = {"fitness": float(ev.fitness[0])}
    grouped = 0
    for group in GROUPS:
        n = int(contacts[:, masks[group]].sum())
        out[group] = n / total
        grouped += n
    out["other"] = (int(contacts.sum()) - grouped) / total
    step = np.linalg.norm(np.diff(vertices[:, PELVIS], axis=0), axis=1) * 1000.0
    out["pelvis_median_mm"] = float(np.median(step))
    out["pelvis_max_mm"] = float(step.max())
    return out


def best_runs(db: str | Path, c: Comparison) -> dict[Any, dict]:
    """Per value: its best run's id, cell, seed, final best, config and the
    gait of its last generation's best stickle."""
    out = {}
    with open_store(db) as store:
        for value in c.values:
            mine = [r for r in c.runs if r.cell[c.axis] == value]
            if not mine:
                continue
            best = max(mine, key=lambda r: r.best[-1])
            info = store.run(best.run_id)
            setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
            last = store.generations(best.run_id)[-1]
            genome, _ = store.genome(best.run_id, last.gen, last.best_index)
            out[value] = {
                "run_id": best.run_id,
                "cell": best.cell,
                "seed": best.seed,
                "final": float(best.best[-1]),
                "generation": last.gen,
                "setup": setup,
                "gait": gait(setup, genome),
            }
    return out


def grids(c: Comparison, best: dict[Any, dict]) -> list[Grid]:
    """The comparison and the best runs (`best_runs`) as tables: final
    bests, tests (Holm p < 0.05 marked), gaits."""
    finals = Grid(
        text_columns(["cell", *(str(v) for v in c.values)]),
        [
            [cell] + [fmt_interval(by[v]) if v in by else "" for v in c.values]
            for cell, by in c.cells.items()
        ],
        "Final best (m in +x), mean over seeds with a 95% t interval, "
        f"{plural(len(c.runs), 'run')} of sweep `{c.record.name}`:",
    )
    tests = Grid(
        text_columns(["cell", "a - b", "difference", "p", "p (Holm)"], keys=2),
        [
            [
                t.cell,
                f"{t.a} - {t.b}",
                f"{t.difference:+.3f}",
                f"{t.p:.2g}",
                f"{t.p_holm:.2g}",
            ]
            for t in c.tests
        ],
        "Welch's t-test per cell (two-sided), Holm-adjusted over all "
        f"{len(c.tests)} tests (difference of means a - b, m):",
        marked=frozenset((i, 4) for i, t in enumerate(c.tests) if t.p_holm < 0.05),
    )
    rows, moved = [], []
    for value, b in best.items():
        g = b["gait"]
        rest = cell_label({k: v for k, v in b["cell"].items() if k != c.axis})
        rows.append(
            [
                str(value),
                f"{rest}, seed {b['seed']}",
                f"{b['final']:.3f}",
                *(f"{g[k]:.0%}" for k in ("hands", "knees", "feet", "other")),
                f"{g['pelvis_median_mm']:.1f}",
                f"{g['pelvis_max_mm']:.1f}",
            ]
        )
        if g["fitness"] != b["final"]:
            moved.append(f"{value}: re-simulated fitness {g['fitness']:.6f}")
    gaits = Grid(
        text_columns(
            [
                c.axis,
                "cell, seed",
                "final best",
                "hands",
                "knees",
                "feet",
                "other",
                "pelvis median (mm)",
                "pelvis max (mm)",
            ],
            keys=2,
        ),
        rows,
        "The best run of each (its last generation's best stickle, re-simulated): "
        "ground contacts by body part, pelvis movement per frame:",
        note="; ".join(moved),
    )
    return [finals, tests, gaits]


def markdown(c: Comparison, best: dict[Any, dict]) -> str:
    """The comparison's tables (`grids`) as Markdown."""
    return "\n\n".join(grid_markdown(g) for g in grids(c, best))


def replay_best(
    best: dict[Any, dict],
    folder: str | Path,
    console=None,
    device: str | None = None,
) -> list[Path]:
    """Run each value's best run alone from its stored configuration into
    FOLDER/best-VALUE (a sweep keeps no populations; a lone run gives the
    sweep's bits), check that its last best equals the sweep's, and replay
    that generation's best stickle into FOLDER/best-VALUE/replay.html.
    best: `best_runs`; device: the OpenCL device of the runs and replays."""
    pages = []
    for value, b in best.items():
        run = Path(folder) / f"best-{value}"
        evolve(b["setup"], run, console, device=device)
        with open_store(run) as store:
            last = store.generations(store.run().run_id)[-1]
        if last.best != b["final"]:
            raise StickleError(
                f"{run}: the lone run's last best {last.best} is not the "
                f"sweep's {b['final']}"
            )
        pages += replay_run(run, "last", 1, device=device, console=console)
    return pages
