"""Values as the results file stores them, and the checks that what is read
back is what it claims, before it is used: float64 arrays as blobs (raw
little-endian float64 bytes, the shape as a JSON list: a sane shape, the
size it needs, finite numbers), JSON objects, a `generations` row, and the
time stamps written. Bytes are data: they are never unpickled or evaluated.
"""

import json
from collections.abc import Sequence
from datetime import UTC, datetime

import numpy as np

from ..errors import StickleError
from .records import GenerationStats


def now() -> str:
    """The time stamp the file's rows are written with (UTC, seconds)."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def json_object(text: str, what: str) -> dict:
    """Stored JSON text that must be an object; else one StickleError naming
    `what` (the file, the run and the field)."""
    try:
        data = json.loads(text)
    except (TypeError, ValueError, RecursionError) as e:
        raise StickleError(f"{what} is not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise StickleError(f"{what} is not a JSON object")
    return data


def checked_generation(row: Sequence, what: str) -> GenerationStats:
    """A stored `generations` row (gen, best, mean, median, worst, best_index,
    eval_seconds, host_seconds), checked: whole numbers for gen and
    best_index (not negative), finite numbers for the scores and times; else
    one StickleError naming `what` (the file and the run) and the
    generation."""
    gen = row[0]
    for name, v in zip(GenerationStats.__dataclass_fields__, row, strict=True):
        whole = name in ("gen", "best_index")
        if (
            isinstance(v, bool)
            or not isinstance(v, int if whole else int | float)
            or (not whole and not np.isfinite(v))
        ):
            raise StickleError(
                f"{what}, generation {gen!r}: its {name} is {v!r}, not a "
                f"{'whole' if whole else 'finite'} number (the file is damaged)"
            )
    if row[5] < 0:
        raise StickleError(
            f"{what}, generation {gen}: its best_index is {row[5]} (the file is "
            "damaged)"
        )
    return GenerationStats(*row)


def f8_bytes(a: np.ndarray) -> bytes:
    """An array's raw little-endian float64 bytes (its shape kept apart)."""
    return np.ascontiguousarray(a, dtype="<f8").tobytes()


def to_blob(a: np.ndarray) -> tuple[str, bytes]:
    """(shape as a JSON list, raw little-endian float64 bytes) of an array."""
    return json.dumps(list(np.shape(a))), f8_bytes(a)


def from_blob(
    shape: str | list[int], blob: bytes, what: str = "a stored array"
) -> np.ndarray:
    """The float64 array stored by `to_blob` (a writable copy), checked: a
    shape of at most 8 sizes, bytes that fill it, finite numbers; else one
    StickleError naming `what`."""
    try:
        dims = json.loads(shape) if isinstance(shape, str) else shape
    except ValueError:
        dims = None
    if (
        not isinstance(dims, list)
        or len(dims) > 8
        or not all(
            isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in dims
        )
    ):
        raise StickleError(f"{what} has a damaged shape {shape!r}")
    if not isinstance(blob, bytes) or len(blob) != 8 * int(np.prod(dims)):
        size = len(blob) if isinstance(blob, bytes) else None
        raise StickleError(
            f"{what} holds {size} bytes, not the {8 * int(np.prod(dims))} of its "
            f"shape {dims}"
        )
    a = np.frombuffer(blob, dtype="<f8").reshape(dims).astype(np.float64)
    if not np.isfinite(a).all():
        raise StickleError(f"{what} holds NaN or infinity")
    return a


def genome_blob(shape: str, blob: bytes, what: str, batch: bool) -> np.ndarray:
    """`from_blob` of stored genomes: (n, n_dof, ns, 2) if `batch`, else one
    (n_dof, ns, 2); another number of axes is one StickleError."""
    g = from_blob(shape, blob, what)
    if g.ndim != 3 + batch or g.shape[-1] != 2 or 0 in g.shape:
        want = "(stickles, n_dof, ns, 2)" if batch else "(n_dof, ns, 2)"
        raise StickleError(f"{what} has shape {list(g.shape)}, not {want}")
    return g
