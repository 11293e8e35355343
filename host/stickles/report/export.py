"""The report's machine-readable files: CSV always, Parquet where pyarrow is
importable (`pip install pyarrow`)."""

import csv
import math
from pathlib import Path
from typing import Any

from ..outputs import atomic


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
