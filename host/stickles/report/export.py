"""The report's machine-readable files: CSV always, Parquet where pyarrow is
importable (`pip install 'stickles[analysis]'`); and `stickles export`, one
table of any results file (stickles.report.results) into one file."""

import csv
import math
from pathlib import Path
from typing import Any

from ..errors import StickleError
from ..outputs import atomic, check_file, make_parents
from .results import table_rows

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
            f"--out {out}: writing Parquet needs pyarrow: pip install "
            "'stickles[analysis]' (or give a .csv name)"
        )
    rows = table_rows(db, table, sweep)
    make_parents(out)
    if pyarrow is not None:
        with atomic(out) as tmp:
            pyarrow.parquet.write_table(pyarrow.Table.from_pylist(rows), tmp)
    else:
        write_csv(out, rows)
    return out, len(rows)
