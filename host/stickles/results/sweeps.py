"""A results file's sweeps read back: the `sweeps` and `sweep_runs` tables
and what the sweep's runs hold (the writes are stickles.results.write's).

Each function takes an open `Store` and a sweep id; the spec comes back as
its JSON text (stickles.sweep.store reads it into a `SweepSpec`).
"""

from typing import Any

from .records import RunInfo, StoredRun
from .store import Store
from .values import json_object


def sweep_rows(store: Store) -> list[tuple[str, str, str, str]]:
    """(sweep id, name, spec JSON, created) of the file's sweeps, oldest
    first."""
    return store.db.execute(
        "SELECT sweep_id, name, spec, created FROM sweeps ORDER BY created, rowid"
    ).fetchall()


def spec_text(store: Store, sweep_id: str) -> str | None:
    """The spec JSON of sweep `sweep_id`, or None when the file does not
    hold it."""
    row = store.db.execute(
        "SELECT spec FROM sweeps WHERE sweep_id = ?", (sweep_id,)
    ).fetchone()
    return None if row is None else row[0]


def done_ids(store: Store, sweep_id: str) -> set[str]:
    """The run ids of the sweep's finished runs."""
    rows = store.db.execute(
        "SELECT run_id FROM runs WHERE sweep_id = ? AND status = 'done'", (sweep_id,)
    ).fetchall()
    return {r[0] for r in rows}


def run_statuses(store: Store, sweep_id: str) -> dict[str, str]:
    """Every run of the sweep in the file, by id: its status."""
    return dict(
        store.db.execute(
            "SELECT run_id, status FROM runs WHERE sweep_id = ?", (sweep_id,)
        ).fetchall()
    )


def generations_written(store: Store, sweep_id: str) -> int:
    """The generations the file holds of the sweep's runs."""
    return store.db.execute(
        "SELECT count(*) FROM generations g JOIN runs r ON r.run_id = g.run_id"
        " WHERE r.sweep_id = ?",
        (sweep_id,),
    ).fetchone()[0]


def pace_totals(store: Store, sweep_id: str) -> tuple:
    """(mean wall seconds a run, workers, total kernel seconds, total host
    seconds, last finished) over the sweep's finished runs."""
    return store.db.execute(
        "SELECT avg(s.wall_seconds), count(DISTINCT s.worker),"
        " total(r.kernel_seconds), total(r.host_seconds), max(s.finished)"
        " FROM sweep_runs s JOIN runs r ON r.run_id = s.run_id"
        " WHERE s.sweep_id = ?",
        (sweep_id,),
    ).fetchone()


def run_work(store: Store, sweep_id: str) -> list[tuple]:
    """Per run with generations: (run id, host, engine, precision,
    generations written, the seconds they took: evaluation and host)."""
    return store.db.execute(
        "SELECT r.run_id, r.host, r.engine, r.precision, count(g.gen),"
        " total(g.eval_seconds + g.host_seconds) FROM runs r"
        " JOIN generations g ON g.run_id = r.run_id WHERE r.sweep_id = ?"
        " GROUP BY r.run_id",
        (sweep_id,),
    ).fetchall()


def _cell(store: Store, run_id: str, text: str) -> dict[str, Any]:
    return json_object(text, f"{store.path}: run {run_id}: its sweep cell")


def written_cells(store: Store, sweep_id: str) -> dict[str, dict[str, Any]]:
    """The cells of the sweep's finished runs, by run id."""
    return {
        r: _cell(store, r, c)
        for r, c in store.db.execute(
            "SELECT run_id, cell FROM sweep_runs WHERE sweep_id = ?", (sweep_id,)
        )
    }


def run_configs(store: Store, sweep_id: str) -> dict[str, str]:
    """run_id -> stored config JSON of every run of the sweep."""
    return dict(
        store.db.execute(
            "SELECT run_id, config FROM runs WHERE sweep_id = ?", (sweep_id,)
        ).fetchall()
    )


def done_runs(store: Store, sweep_id: str) -> list[StoredRun]:
    """The sweep's finished runs with their cells, in the order they were
    written."""
    rows = store.db.execute(
        "SELECT s.cell, r.* FROM runs r JOIN sweep_runs s"
        " ON r.run_id = s.run_id WHERE s.sweep_id = ? AND r.status = 'done'"
        " ORDER BY s.rowid",
        (sweep_id,),
    ).fetchall()
    table = store.generation_table(sweep_id)
    return [
        StoredRun.of(RunInfo(*row), _cell(store, row[0], cell), table)
        for cell, *row in rows
    ]
