"""The claims' verdicts on the live page (`stickles sweep serve --claims`).

Each claim waits for the runs of the grid cells its tests read
(`stickles.claims.verdicts.claim_cells`); once none of them is left, its row
is the one `stickles sweep report --claims` gives on the file as it stands
(the report's claims table). The p-values are Holm-adjusted over the file's
claims as the report adjusts them, so the verdicts shown are final once no
claim waits. A finished run's statistics (its final best's gait
re-simulated) are worked out once.
"""

import threading
from typing import Any

from ..claims.parse import ClaimsFile
from ..claims.verdicts import claim_cells, evaluate_claims
from ..measures.runstats import RunStats, run_stats
from ..results.store import Store
from ..results.sweeps import done_runs
from ..sweep.store import SweepRecord
from .views import claims_grid


def waiting_text(runs: int) -> str:
    """The verdict cell of a claim still waiting for `runs` runs (> 0)."""
    return f"waiting for {runs} run{'' if runs == 1 else 's'}"


class LiveClaims:
    """A claims file's verdicts on a sweep's file while it fills in."""

    def __init__(self, claims: ClaimsFile):
        self.claims = claims
        self._lock = threading.Lock()
        self._sweep_id: str | None = None
        self._cells: list[list[int]] = []  # per claim, as claim_cells gives
        self._stats: dict[str, RunStats] = {}  # by run id, of finished runs
        self._rows: tuple[tuple[str, ...], list[list[str]]] | None = None

    def view(self, store: Store, record: SweepRecord, runs: list) -> dict[str, Any]:
        """The claims table of the sweep `record` of `store` (runs: its
        stickles.results.records.StoredRun): the report's columns, one row per
        claim (a waiting claim's verdict says for how many runs), the
        verdict rule and the runs each claim waits for."""
        with self._lock:
            if record.sweep_id != self._sweep_id:
                self._sweep_id, self._stats, self._rows = record.sweep_id, {}, None
                self._cells = [claim_cells(c, record.spec) for c in self.claims.claims]
            done = [r for r in runs if r.info.status == "done"]
            seeds = len(record.spec.seeds)
            left = [seeds - sum(r.cell == c for r in done) for c in record.spec.cells()]
            waiting = [sum(left[i] for i in mine) for mine in self._cells]
            rows = self._report_rows(store, record) if 0 in waiting else []
        grid = claims_grid([], self.claims.alpha)  # the report's columns and rule
        out = []
        for i, (claim, n) in enumerate(zip(self.claims.claims, waiting, strict=True)):
            if n == 0:
                out.append(rows[i])
                continue
            row = dict.fromkeys(grid.names, "")
            row.update(claim=f"{claim.name}: {claim.text}", test=claim.test)
            row["verdict"] = waiting_text(n)
            out.append(list(row.values()))
        return {
            "file": self.claims.path.name,
            "columns": grid.names,
            "rows": out,
            "rule": grid.note,
            "waiting": waiting,
        }

    def _report_rows(self, store: Store, record: SweepRecord) -> list[list[str]]:
        """The report's claims rows on the file's finished runs, worked out
        again only when those change."""
        runs = done_runs(store, record.sweep_id)
        key = tuple(r.run_id for r in runs)
        if self._rows is not None and self._rows[0] == key:
            return self._rows[1]
        new = [r for r in runs if r.run_id not in self._stats]
        self._stats.update((s.run_id, s) for s in run_stats(store, new))
        stats = [self._stats[r.run_id] for r in runs]
        results = evaluate_claims(self.claims, record.spec, stats)
        rows = claims_grid(results, self.claims.alpha).rows
        self._rows = key, rows
        return rows
