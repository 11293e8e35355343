"""What the live page (stickles.report.serve) sends of a results file, as
values ready for JSON (NaN as null): the file's index (its sweeps and the
runs outside any sweep), a sweep's cells with the mean best by generation
and its 95% interval (stickles.figures.facets.band, as Figure 7 draws it),
the layout of Figure 7's panels, the runs a page at a time, one run's
generations, and where the time went, per host.

A poll sends what changed only: `since` is the `cursor` of the previous
poll (a few seconds before it read the file), and the runs updated
at or after it come a page at a time, keyed by (updated, run id) after
`after`, at most PAGE to a page; a cell's band is sent again when one of
its runs was updated.
"""

import math
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Setup
from ..errors import StickleError
from ..figures.colours import colour
from ..figures.facets import (
    band,
    facet_cells,
    in_cell,
    line_axis,
    line_values,
    panel_grid,
)
from ..labels import cell_label, cell_title, short
from ..measures import atlas
from ..results.records import StoredRun
from ..results.store import Store
from ..results.values import now
from ..sweep.store import SweepRecord, sweeps
from .results import run_rows

PAGE_ROWS = 100  # runs a page of /runs.json holds at most
RATE_BINS = 40  # spans of the rate over time
CURSOR_SLACK = 3.0  # seconds a poll's cursor lies behind its reading
ROW_KEYS = (
    "run_id",
    "name",
    "status",
    "seed",
    "engine",
    "precision",
    "host",
    "generations",
    "gen0_best",
    "last_best",
    "best_so_far",
    "kernel_seconds",
    "host_seconds",
    "created",
    "updated",
)
# what a page of runs holds of each (the runs table's columns)
PAGE_KEYS = (
    "run_id",
    "cell",
    "seed",
    "status",
    "engine",
    "host",
    "generations",
    "last_best",
    "best_so_far",
    "kernel_seconds",
    "host_seconds",
    "best_gen",
    "best",
)
GENERATION_KEYS = ("best", "mean", "median", "worst", "eval_seconds", "host_seconds")


def plain(value: Any) -> Any:
    """A JSON-ready value with every float that is not finite as None (JSON
    has no NaN), through dicts, lists and tuples."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value


def _value(x: Any) -> Any:
    """x for JSON: a float rounded to 4 decimals (0.1 mm), NaN as None."""
    if isinstance(x, float | np.floating):
        return None if math.isnan(x) else round(float(x), 4)
    return x


def numbers(values: np.ndarray) -> list[float | None]:
    """(G,) floats for JSON, rounded to 4 decimals (NaN: None)."""
    return [_value(float(v)) for v in values]


def hex_colour(i: int) -> str:
    """The i-th line colour of the report's figures as #rrggbb."""
    return "#" + "".join(f"{round(255 * c):02x}" for c in colour(i))


def run_row(r: StoredRun, path: str | Path) -> dict[str, Any]:
    """A run's row of the page's runs table (the `runs` table's columns of
    ROW_KEYS, its cell's title, the generation of its best) and its best
    score by generation (G,)."""
    full = run_rows([r], path)[0]
    row = {k: _value(full[k]) for k in ROW_KEYS}
    row["cell"] = cell_title(r.cell)
    row["best_gen"] = int(r.best.argmax()) if r.generations else None
    row["best"] = numbers(r.best)
    return row


def cursor() -> str:
    """The `since` of the next poll: CURSOR_SLACK seconds before now, as the
    file's time stamps go (a run written after this poll read the file has
    a later `updated`, and the slack covers a writer's clock behind ours;
    the page reads everything again should its runs' generations fall
    short of the status's count)."""
    return now(CURSOR_SLACK)


def file_index(store: Store, runs: list[StoredRun]) -> dict[str, Any]:
    """The file's sweeps (name, id, runs planned, written and done) and its
    runs outside any sweep (their rows, curves left out)."""
    records = sweeps(store)
    ids = {s.sweep_id for s in records}
    out = []
    for s in records:
        mine = [r for r in runs if r.info.sweep_id == s.sweep_id]
        out.append(
            {
                "name": s.name,
                "sweep_id": s.sweep_id,
                "created": s.created,
                "runs": s.spec.n_runs,
                "written": len(mine),
                "done": sum(r.info.status == "done" for r in mine),
            }
        )
    lone = [r for r in runs if r.info.sweep_id not in ids]
    rows = [
        {k: v for k, v in run_row(r, store.path).items() if k != "best"} for r in lone
    ]
    return {"sweeps": out, "runs": rows}


def runs_page(
    runs: list[StoredRun],
    path: str | Path,
    since: str,
    after: str,
    limit: int = PAGE_ROWS,
) -> dict[str, Any]:
    """The rows (PAGE_KEYS of run_row) of the runs of the results file `path`
    updated at or after `since`
    whose key "UPDATED|RUN_ID" comes after `after` ("" before all), at most
    `limit`, oldest first; `after`: this page's last key, `more`: whether
    more follow."""
    if not 1 <= limit <= PAGE_ROWS:
        raise StickleError(f"limit={limit}: give 1 to {PAGE_ROWS} rows a page")
    key = after.split("|", 1) if after else ["", ""]
    start = (key[0], key[1] if len(key) > 1 else "")
    chosen = sorted(
        (
            r
            for r in runs
            if r.info.updated >= since and (r.info.updated, r.run_id) > start
        ),
        key=lambda r: (r.info.updated, r.run_id),
    )
    page = chosen[:limit]
    last = f"{page[-1].info.updated}|{page[-1].run_id}" if page else after
    return {
        "rows": [
            {k: v for k, v in run_row(r, path).items() if k in PAGE_KEYS} for r in page
        ],
        "after": last,
        "more": len(chosen) > limit,
    }


def figure7_layout(record: SweepRecord) -> dict[str, Any]:
    """Figure 7's panels, in rows of `columns` as the report draws them: per
    facet cell its title and, per value of the line axis, the label, colour
    and index of its grid cell (in record.spec.cells() order)."""
    axes = record.spec.axes
    line = line_axis(axes)
    cells = record.spec.cells()
    panels = []
    keys, facets = facet_cells(axes)
    for facet in facets:
        lines = []
        for j, value in enumerate(line_values(axes)):
            index = next(
                (i for i, c in enumerate(cells) if in_cell(c, facet, line, value)), None
            )
            if index is not None:
                label = "all runs" if line is None else f"{short(line)} = {value}"
                lines.append({"label": label, "colour": hex_colour(j), "cell": index})
        panels.append({"title": cell_title(facet, sep=" = "), "lines": lines})
    return {"panels": panels, "columns": panel_grid(keys, axes, len(facets))[1]}


def best_cells(record: SweepRecord, runs: list[StoredRun]) -> list[dict[str, Any]]:
    """Each grid cell's label and title, its seeds done, and its best so far
    (any run, finished or not) with the run and generation that reached it."""
    out = []
    for cell in record.spec.cells():
        mine = [r for r in runs if r.cell == cell]
        done = [r for r in mine if r.info.status == "done"]
        row: dict[str, Any] = {
            "cell": cell_label(cell),
            "title": cell_title(cell),
            "seeds_done": len(done),
            "seeds": len(record.spec.seeds),
            "best_so_far": None,
            "run_id": None,
            "generation": None,
        }
        for r in mine:
            if r.generations and (
                row["best_so_far"] is None or r.best.max() > row["best_so_far"]
            ):
                gen = int(r.best.argmax())
                row.update(
                    best_so_far=float(r.best[gen]), run_id=r.run_id, generation=gen
                )
        out.append(row)
    return out


def cell_bands(
    record: SweepRecord, runs: list[StoredRun], since: str
) -> list[dict[str, Any]]:
    """Of each grid cell with a run updated at or after `since`: its index,
    its runs with generations (n) and done, and the mean best by generation
    over them with its 95% t interval (low, high), each (G,)."""
    out = []
    for i, cell in enumerate(record.spec.cells()):
        mine = [r for r in runs if r.cell == cell]
        if not any(r.info.updated >= since for r in mine):
            continue
        curves = [r.best for r in mine if r.generations]
        mean, low, high = band(curves) if curves else (np.empty(0),) * 3
        out.append(
            {
                "cell": i,
                "n": len(curves),
                "done": sum(r.info.status == "done" for r in mine),
                "mean": numbers(mean),
                "low": numbers(low),
                "high": numbers(high),
            }
        )
    return out


def run_view(store: Store, r: StoredRun, start: int) -> dict[str, Any]:
    """One run: its row, its generations' columns from generation `start`
    on (GENERATION_KEYS and best_so_far, each (G - start,)), the
    generations its experiment plans, and whether it keeps an archive."""
    setup = Setup.from_json(r.info.config, f"{store.path}: run {r.run_id}")
    exp = setup.experiment
    row = {k: v for k, v in run_row(r, store.path).items() if k != "best"}
    columns = {k: numbers(getattr(r, k)[start:]) for k in GENERATION_KEYS}
    best = np.maximum.accumulate(r.best) if r.generations else r.best
    columns["best_so_far"] = numbers(best[start:])
    return {
        "row": row,
        "from": start,
        "columns": columns,
        "planned": exp.total_generations,
        "strategy": exp.strategy,
        "qd": atlas.is_qd(setup),
        "title": f"{setup.body.name}, {setup.world.name}, NS={exp.controller.ns}, "
        f"seed {exp.seed}",
    }


def _seconds(stamp: str) -> float | None:
    """A stored time stamp as POSIX seconds (None: not a time stamp)."""
    try:
        return datetime.fromisoformat(stamp).timestamp()
    except (TypeError, ValueError):
        return None


def time_split(runs: list[StoredRun]) -> dict[str, Any]:
    """Per host: its runs, generations, kernel and host seconds; and each
    host's generations written per second over RATE_BINS spans of the
    runs' time, each run's generations spread evenly from its `created`
    to its `updated` (start: seconds since the first run's creation; a run
    whose time stamps are not is left out of the rate)."""
    hosts: dict[str, dict[str, Any]] = {}
    for r in runs:
        h = hosts.setdefault(
            r.info.host,
            {
                "host": r.info.host,
                "runs": 0,
                "generations": 0,
                "kernel": 0.0,
                "other": 0.0,
            },
        )
        h["runs"] += 1
        h["generations"] += r.generations
        h["kernel"] += r.info.kernel_seconds
        h["other"] += r.info.host_seconds
    spans = []
    for r in runs:
        a, b = _seconds(r.info.created), _seconds(r.info.updated)
        if r.generations and a is not None and b is not None:
            spans.append((r.info.host, a, b, r.generations))
    rate: dict[str, Any] = {"start": [], "hosts": {}}
    if spans:
        t0 = min(s[1] for s in spans)
        t1 = max(max(s[2] for s in spans), t0 + 1.0)
        edges = np.linspace(t0, t1, RATE_BINS + 1)
        width = edges[1] - edges[0]
        for host, a, b, n in spans:
            b = max(b, a + 1e-3)
            overlap = np.clip(
                np.minimum(edges[1:], b) - np.maximum(edges[:-1], a), 0, None
            )
            per = rate["hosts"].setdefault(host, np.zeros(RATE_BINS))
            per += n * overlap / (b - a) / width
        rate["start"] = numbers(edges[:-1] - t0)
        rate["hosts"] = {h: numbers(v) for h, v in rate["hosts"].items()}
    for h in hosts.values():
        h["kernel"], h["other"] = _value(h["kernel"]), _value(h["other"])
    return {"hosts": list(hosts.values()), "rate": rate}
