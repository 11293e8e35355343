"""An outside optimiser's state as plain JSON data, and back, exactly (what
`stickles.Recorder.generation(X, fitness, state=...)` stores in the run's
checkpoint).

    data = to_plain(state, "state")   # JSON-able; one StickleError if not data
    state = from_plain(data, where)   # equal to the state, arrays and all

A state is, at any depth up to MAX_DEPTH: None, a bool, an int, a finite
float, a str; a dict whose keys are strings; a list or a tuple (it comes
back as a list); a numpy scalar (it comes back as the Python bool, int or
float it holds); a numpy array of bools, integers (8 to 64 bits, signed or
not) or finite floats (16, 32 or 64 bits), of any shape. An array comes back
as an array of the same shape, dtype (in the machine's byte order) and
values, bit for bit: it is stored as {ARRAY: dtype name, "shape": [...],
"b64": its little-endian bytes in C order, base64}, so a dict of the state
may not hold the key ARRAY itself. Anything else (an object, NaN or infinity,
which JSON cannot carry, a complex number, a key that is not a string, a
dict that holds itself) is one StickleError naming where in the state it
is. Nothing is pickled or evaluated: what is read back is checked to be of
these kinds, so a damaged file is a StickleError too.
"""

import math
from base64 import b64decode, b64encode
from typing import Any

import numpy as np

from ..errors import StickleError

ARRAY = "__ndarray__"  # the key that marks a stored array
MAX_DEPTH = 64  # dicts and lists within each other
DTYPES = frozenset(
    ["bool", "float16", "float32", "float64"]
    + [f"{s}int{b}" for s in ("", "u") for b in (8, 16, 32, 64)]
)
ACCEPTED = (
    "None, bools, ints, finite floats, strings, dicts with string keys, lists, "
    "tuples, numpy scalars, numpy arrays of bools, integers or finite floats"
)


def _refused(where: str, what: str) -> StickleError:
    return StickleError(f"{where} {what}; a state holds only {ACCEPTED}")


def _finite(x: float, where: str) -> float:
    if not math.isfinite(x):
        raise _refused(where, f"is {x}: JSON cannot carry NaN or infinity")
    return x


def _array(a: np.ndarray, where: str) -> dict[str, Any]:
    if a.dtype.name not in DTYPES:
        raise _refused(where, f"is an array of {a.dtype}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise _refused(
            where, "is an array holding NaN or infinity, which JSON cannot carry"
        )
    raw = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes()
    return {ARRAY: a.dtype.name, "shape": list(a.shape), "b64": b64encode(raw).decode()}


def to_plain(value: Any, where: str = "state", depth: int = 0) -> Any:
    """`value` as JSON-able data (see the module's doc), or one StickleError
    naming `where` in it (e.g. "state['C'][2]") and what it is."""
    if depth > MAX_DEPTH:
        raise _refused(where, f"is nested more than {MAX_DEPTH} deep (or holds itself)")
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return _finite(float(value), where)
    if isinstance(value, np.ndarray):
        return _array(value, where)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating) and value.dtype.name in DTYPES:
        return _finite(float(value), where)
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise _refused(where, f"has the key {k!r}, not a string")
            if k == ARRAY:
                raise _refused(where, f"has the key {ARRAY!r}, which marks an array")
            out[k] = to_plain(v, f"{where}[{k!r}]", depth + 1)
        return out
    if isinstance(value, list | tuple):
        return [to_plain(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value)]
    raise _refused(where, f"is of type {type(value).__name__}")


def _stored_array(data: dict, where: str) -> np.ndarray:
    dtype, shape, text = data.get(ARRAY), data.get("shape"), data.get("b64")
    if (
        set(data) != {ARRAY, "shape", "b64"}
        or dtype not in DTYPES
        or not isinstance(shape, list)
        or not all(type(n) is int and n >= 0 for n in shape)
        or not isinstance(text, str)
    ):
        raise StickleError(f"{where} is a damaged array")
    little = np.dtype(dtype).newbyteorder("<")
    try:
        raw = b64decode(text, validate=True)
    except ValueError:
        raise StickleError(f"{where} is a damaged array (not base64)") from None
    if len(raw) != little.itemsize * math.prod(shape):
        raise StickleError(
            f"{where} is a damaged array ({len(raw)} bytes, not those of {dtype} "
            f"{shape})"
        )
    a = np.frombuffer(raw, dtype=little).reshape(shape)
    if (little.kind == "f" and not np.isfinite(a).all()) or (
        little.kind == "b" and (np.frombuffer(raw, np.uint8) > 1).any()
    ):
        raise StickleError(f"{where} is a damaged array (values not {dtype})")
    return a.astype(little.newbyteorder("="))


def from_plain(data: Any, where: str, depth: int = 0) -> Any:
    """What `to_plain` stored as `data`, checked to be of its kinds; else one
    StickleError naming `where`."""
    if depth > MAX_DEPTH:
        raise StickleError(f"{where} is nested more than {MAX_DEPTH} deep")
    if data is None or isinstance(data, bool | int | str):
        return data
    if isinstance(data, float):
        if not math.isfinite(data):
            raise StickleError(f"{where} holds {data}, which is not stored data")
        return data
    if isinstance(data, dict):
        if ARRAY in data:
            return _stored_array(data, where)
        return {k: from_plain(v, f"{where}[{k!r}]", depth + 1) for k, v in data.items()}
    if isinstance(data, list):
        return [from_plain(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(data)]
    raise StickleError(f"{where} holds a {type(data).__name__}, not stored data")
