"""Float64 arrays as SQLite blobs: one owner of how the results file stores
an array (raw little-endian float64 bytes, its shape as a JSON list) and of
the checks that bytes read back are what they claim (a sane shape, the size
it needs, finite numbers) before they are used. Bytes are data: they are
never unpickled or evaluated.
"""

import json

import numpy as np

from ..errors import StickleError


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
    return finite_f8(blob, dims, what)


def finite_f8(raw: bytes, shape, what: str) -> np.ndarray:
    """Little-endian float64 bytes of the right size as an array of `shape`,
    every number finite (else one StickleError naming `what`)."""
    a = np.frombuffer(raw, dtype="<f8").reshape(shape).astype(np.float64)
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
