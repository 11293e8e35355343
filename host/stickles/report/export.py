"""The report's machine-readable files: CSV always, Parquet where pyarrow is
importable (`pip install 'stickles[analysis]'`), and the rows of claims.csv
(`claim_rows`); and `stickles export`, one table of any results file
(stickles.report.results) into one file."""

import csv
import math
from pathlib import Path
from typing import Any

from ..claims.verdicts import BlockResult, ClaimResult
from ..errors import StickleError
from ..labels import cell_label
from ..outputs import atomic, check_file, make_parents
from .results import INSTALL_ANALYSIS, table_rows

TABLE_FILES = (".csv", ".parquet")


def write_csv(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Rows as CSV with the first row's keys as header; NaN as empty."""
    with atomic(path) as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else [])
        writer.writeheader()
        writer.writerows(
            {
                k: "" if isinstance(v, float) and math.isnan(v) else v
                for k, v in row.items()
            }
            for row in rows
        )
    return path


def pyarrow_module():
    """pyarrow (with pyarrow.parquet loaded), or None where not installed."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        return None
    return pyarrow


def write_tables(
    folder: Path, tables: dict[str, list[dict[str, Any]]]
) -> tuple[list[Path], bool]:
    """STEM.csv for every table, and STEM.parquet with pyarrow; returns the
    files and whether Parquet was written."""
    files = [write_csv(folder / f"{stem}.csv", rows) for stem, rows in tables.items()]
    pyarrow = pyarrow_module()
    if pyarrow is None:
        return files, False
    for stem, rows in tables.items():
        path = folder / f"{stem}.parquet"
        with atomic(path) as tmp:
            pyarrow.parquet.write_table(pyarrow.Table.from_pylist(rows), tmp)
        files.append(path)
    return files, True


def export_table(
    db: str | Path,
    table: str,
    out: str | Path,
    sweep: str | None = None,
    force: bool = False,
) -> tuple[Path, int]:
    """One table of a results file into `out` (.csv, or .parquet with
    pyarrow), checked before anything is read; returns the file and its
    number of rows."""
    out = check_file(out, TABLE_FILES, "--out", force)
    parquet = out.suffix.lower() == ".parquet"
    pyarrow = pyarrow_module() if parquet else None
    if parquet and pyarrow is None:
        raise StickleError(
            f"--out {out}: writing Parquet needs pyarrow: {INSTALL_ANALYSIS} "
            "(or give a .csv name)"
        )
    rows = table_rows(db, table, sweep)
    make_parents(out)
    if pyarrow is not None:
        with atomic(out) as tmp:
            pyarrow.parquet.write_table(pyarrow.Table.from_pylist(rows), tmp)
    else:
        write_csv(out, rows)
    return out, len(rows)


def claim_rows(results: list[ClaimResult]) -> list[dict[str, Any]]:
    """claims.csv: one row per claim (block "all") and one per block."""
    rows = []
    for r in results:
        c = r.claim
        base = {
            "claim": c.name,
            "text": c.text,
            "statistic": c.statistic,
            "test": c.test,
            "direction": c.direction or "equivalent",
        }
        rows.append(
            {
                **base,
                "block": "all",
                "verdict": r.verdict,
                "p_holm": r.p_holm,
                "p_against_holm": r.p_against_holm,
                "p": r.p_for,
                "p_against": r.p_against,
                "note": r.note,
                **_group_columns(
                    r.blocks[r.decisive] if r.decisive is not None else None
                ),
            }
        )
        for b in r.blocks:
            rows.append(
                {
                    **base,
                    "block": cell_label(b.block),
                    "verdict": "",
                    "p_holm": math.nan,
                    "p_against_holm": math.nan,
                    "p": b.outcome.p_for if b.outcome else math.nan,
                    "p_against": b.outcome.p_against if b.outcome else math.nan,
                    "note": b.note,
                    **_group_columns(b),
                }
            )
    return rows


def _group_columns(block: BlockResult | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for i, key in enumerate(("a", "b")):
        g = block.groups[i] if block is not None and i < len(block.groups) else None
        out[f"{key}_label"] = g.label if g else ""
        out[f"{key}_n"] = g.n if g else 0
        out[f"{key}_mean"] = g.mean if g else math.nan
        out[f"{key}_ci95_low"] = g.low if g and g.low is not None else math.nan
        out[f"{key}_ci95_high"] = g.high if g and g.high is not None else math.nan
    o = block.outcome if block is not None else None
    out["effect_name"] = o.effect_name if o else ""
    out["effect"] = o.effect if o else math.nan
    out["decisive_block"] = cell_label(block.block) if block is not None else ""
    return out
