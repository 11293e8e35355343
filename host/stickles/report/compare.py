"""`stickles compare-strategies`: a sweep's values of one axis (its strategies,
by default) compared cell by cell, and what the best crawl of each looks like.

For every cell of the other axes and every value of the compared axis: the
final best (the best score of a run's last generation, as the sweep report
has it) as the mean over seeds with a 95% Student t interval
(scipy.stats.t), and for every pair of values Welch's t-test
(scipy.stats.ttest_ind, unequal variances), its p-values Holm-adjusted over
all the sweep's pairs and cells together (stickles.stats).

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
from scipy import stats

from ..config import Setup
from ..engines import evaluate
from ..errors import StickleError
from ..evolve import evolve
from ..labels import cell_label
from ..measures.gait import group_masks
from ..replay.from_run import replay_run
from ..results.store import open_store
from ..stats import Interval, holm, interval
from ..sweep.store import done_runs, one_sweep

GROUPS = ("hands", "knees", "feet")  # body parts of stickles.measures.gait
PELVIS = 0  # vertex 0: the root bone's start (docs/physics.md §1)


@dataclass(frozen=True)
class Summary(Interval):
    """One value of the compared axis in one cell: n seeds' final bests."""

    finals: tuple[float, ...]


@dataclass(frozen=True)
class Test:
    """Welch's t-test of value a against b in one cell (difference a - b)."""

    cell: str
    a: Any
    b: Any
    difference: float
    p: float
    p_holm: float


@dataclass(frozen=True)
class Comparison:
    """A sweep's values of one axis compared: `cells` maps a cell label to
    {value: Summary}; `tests` every Welch test; `runs` the finished runs."""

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
            float(r.stats[-1, 0])
        )
    cells = {c: {v: _summary(f) for v, f in by.items()} for c, by in table.items()}
    raw = []
    for cell, by in table.items():
        for a, b in itertools.combinations(values, 2):
            if len(by.get(a, ())) > 1 and len(by.get(b, ())) > 1:
                p = stats.ttest_ind(by[a], by[b], equal_var=False).pvalue
                diff = float(np.mean(by[a]) - np.mean(by[b]))
                raw.append((cell, a, b, diff, float(p)))
    adjusted = holm([t[4] for t in raw]) if raw else []
    tests = [Test(*t, float(q)) for t, q in zip(raw, adjusted, strict=True)]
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
            best = max(mine, key=lambda r: r.stats[-1, 0])
            info = store.run(best.run_id)
            setup = Setup.from_json(info.config, f"{store.path}: run {info.run_id}")
            last = store.generations(best.run_id)[-1]
            genome, _ = store.genome(best.run_id, last.gen, last.best_index)
            out[value] = {
                "run_id": best.run_id,
                "cell": best.cell,
                "seed": best.seed,
                "final": float(best.stats[-1, 0]),
                "generation": last.gen,
                "setup": setup,
                "gait": gait(setup, genome),
            }
    return out


def _ci(s: Summary | None) -> str:
    if s is None:
        return ""
    if s.low is None:
        return f"{s.mean:.3f} (n=1)"
    return f"{s.mean:.3f} [{s.low:.3f}, {s.high:.3f}]"


def markdown(c: Comparison, best: dict[Any, dict]) -> str:
    """The comparison and the best runs (`best_runs`) as Markdown tables:
    final bests, tests, gaits."""
    record, axis, values, cells, tests, runs = (
        c.record,
        c.axis,
        c.values,
        c.cells,
        c.tests,
        c.runs,
    )
    lines = [
        f"Final best (m in +x), mean over seeds [95% t-interval], "
        f"{len(runs)} runs of sweep `{record.name}`:",
        "",
        "| cell | " + " | ".join(str(v) for v in values) + " |",
        "|---|" + "---:|" * len(values),
    ]
    for cell, by in cells.items():
        lines.append(f"| {cell} | " + " | ".join(_ci(by.get(v)) for v in values) + " |")
    lines += [
        "",
        f"Welch's t-test per cell, Holm-adjusted over all {len(tests)} tests "
        "(difference of means a - b, m):",
        "",
        "| cell | a - b | difference | p | p (Holm) |",
        "|---|---|---:|---:|---:|",
    ]
    for t in tests:
        mark = " *" if t.p_holm < 0.05 else ""
        lines.append(
            f"| {t.cell} | {t.a} - {t.b} | {t.difference:+.3f} | "
            f"{t.p:.2g} | {t.p_holm:.2g}{mark} |"
        )
    lines += [
        "",
        "The best run of each (its last generation's best stickle, re-simulated): "
        "ground contacts by body part, pelvis movement per frame:",
        "",
        f"| {axis} | cell, seed | final best | hands | knees | feet | other | "
        "pelvis median (mm) | pelvis max (mm) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for value, b in best.items():
        g = b["gait"]
        rest = cell_label({k: v for k, v in b["cell"].items() if k != axis})
        lines.append(
            f"| {value} | {rest}, seed {b['seed']} | {b['final']:.3f} | "
            f"{g['hands']:.0%} | {g['knees']:.0%} | {g['feet']:.0%} | "
            f"{g['other']:.0%} | {g['pelvis_median_mm']:.1f} | "
            f"{g['pelvis_max_mm']:.1f} |"
        )
        if g["fitness"] != b["final"]:
            lines.append(f"  (re-simulated fitness {g['fitness']:.6f})")
    return "\n".join(lines)


def replay_best(best: dict[Any, dict], folder: str | Path, console=None) -> list[Path]:
    """Run each value's best run alone from its stored configuration into
    FOLDER/best-VALUE (a sweep keeps no populations; a lone run gives the
    sweep's bits), check that its last best equals the sweep's, and replay
    that generation's best stickle into FOLDER/best-VALUE/replay.html.
    best: `best_runs`."""
    pages = []
    for value, b in best.items():
        run = Path(folder) / f"best-{value}"
        evolve(b["setup"], run, console)
        with open_store(run) as store:
            last = store.generations(store.run().run_id)[-1]
        if last.best != b["final"]:
            raise StickleError(
                f"{run}: the lone run's last best {last.best} is not the "
                f"sweep's {b['final']}"
            )
        pages += replay_run(run, "last", 1, console=console)
    return pages
