"""The state of pyribs objects (an archive, its emitters, their CMA-ES) as
plain JSON data, and back: exact, and without pickle.

    data = to_plain(scheduler)         # a JSON-able dict: path -> leaf
    from_plain(fresh_scheduler, data)  # fresh: built with the same settings

`to_plain` walks the attributes of every pyribs object reachable from the
root (an object reached twice is walked once: the emitters' archive is the
scheduler's) and records each value: arrays as their dtype, shape and bytes
(base64; zlib-compressed where mostly zeros: an archive's empty cells), numpy
generators as their bit generator's state, floats as `float.hex` (exact),
ints, bools, strings and None as themselves, and dicts,
lists and tuples of those. Types, dtypes and modules are settings that the
fresh object already has and are skipped. `from_plain` walks the fresh
object the same way and sets every value from the data: each pyribs object
must be there in both (the same settings build the same objects), and every
value read is checked to be one of those kinds, so a damaged or foreign
checkpoint is a StickleError, never code run.
"""

import base64
import types
import zlib
from typing import Any

import numpy as np

from ..errors import StickleError

DTYPES = ("<f8", "<f4", "<i4", "<i8", "|b1")  # what a stored array may hold


def _ribs(value: Any) -> bool:
    return type(value).__module__.startswith("ribs.") and hasattr(value, "__dict__")


def _skipped(value: Any) -> bool:
    """A setting: a type, dtype or module, or a non-empty dict of them."""
    if isinstance(value, dict) and value:
        return all(_skipped(v) for v in value.values())
    return isinstance(value, types.ModuleType | type | np.dtype)


def _bytes(a: np.ndarray) -> dict[str, str]:
    """An array's bytes as base64, compressed where mostly zeros."""
    raw = a.tobytes()
    if np.count_nonzero(a) < a.size / 2:
        return {"zlib": base64.b64encode(zlib.compress(raw, 1)).decode()}
    return {"b64": base64.b64encode(raw).decode()}


def _leaf(value: Any, path: str, owner: dict[int, str]) -> Any:
    """The plain form of a value that is not a pyribs object."""
    if isinstance(value, np.ndarray):
        if id(value) in owner:
            return {"t": "same", "as": owner[id(value)]}
        owner[id(value)] = path
        a = np.ascontiguousarray(value).reshape(value.shape)
        dtype = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if dtype.str not in DTYPES:
            raise StickleError(f"{path}: cannot store an array of {a.dtype}")
        return {
            "t": "array",
            "dtype": dtype.str,
            "shape": list(a.shape),
            **_bytes(a.astype(dtype)),
        }
    if isinstance(value, np.random.Generator):
        return {"t": "generator", "state": value.bit_generator.state}
    if isinstance(value, bool | np.bool_):
        return {"t": "bool", "v": bool(value)}
    if isinstance(value, np.floating):
        return {"t": "f8", "v": float(value).hex()}
    if isinstance(value, np.integer):
        return {"t": np.dtype(type(value)).str, "v": int(value)}
    if isinstance(value, float):
        return {"t": "float", "v": value.hex()}
    if value is None or isinstance(value, int | str):
        return value
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise StickleError(f"{path}: cannot store a dict with non-string keys")
        return {
            "t": "dict",
            "v": {k: _leaf(v, f"{path}[{k}]", owner) for k, v in value.items()},
        }
    if isinstance(value, list | tuple):
        kind = "list" if isinstance(value, list) else "tuple"
        items = [_leaf(v, f"{path}[{i}]", owner) for i, v in enumerate(value)]
        return {"t": kind, "v": items}
    raise StickleError(f"{path}: cannot store a {type(value).__name__}")


def _objects(root: Any) -> dict[str, Any]:
    """Every pyribs object reachable from `root` (through attributes and
    lists of objects), by attribute path, each once, breadth first."""
    out: dict[str, Any] = {"": root}
    seen = {id(root)}
    todo = [("", root)]
    while todo:
        path, obj = todo.pop(0)
        for name, value in vars(obj).items():
            items = value if isinstance(value, list | tuple) else [value]
            if not items or not all(_ribs(v) for v in items):
                continue
            for i, v in enumerate(items):
                where = f"{path}.{name}" + (f"[{i}]" if v is not value else "")
                if id(v) not in seen:
                    seen.add(id(v))
                    out[where] = v
                    todo.append((where, v))
    return out


def _values(obj: Any) -> list[tuple[str, Any]]:
    """The attributes of a pyribs object that are data: neither settings
    (types, dtypes, modules) nor pyribs objects (or lists of them)."""
    out = []
    for name, value in vars(obj).items():
        items = value if isinstance(value, list | tuple) else [value]
        if _skipped(value) or (items and all(_ribs(v) for v in items)):
            continue
        out.append((name, value))
    return out


def to_plain(root: Any) -> dict[str, Any]:
    """Every value of the pyribs objects under `root`, by attribute path."""
    out: dict[str, Any] = {}
    owner: dict[int, str] = {}
    for path, obj in _objects(root).items():
        for name, value in _values(obj):
            out[f"{path}.{name}"] = _leaf(value, f"{path}.{name}", owner)
    return out


def _value(data: Any, path: str, fresh: Any, made: dict[str, Any]) -> Any:
    """The value `_leaf` wrote as `data`, for the attribute `path` whose
    fresh value is `fresh` (its arrays and generators are filled in place)."""
    if data is None or (isinstance(data, int | str) and not isinstance(data, bool)):
        return data
    if not isinstance(data, dict):
        raise StickleError(f"{path}: not a stored value")
    t, v = data.get("t"), data.get("v")
    if t == "array":
        return _array(data, path, fresh, made)
    if t == "same":
        if data.get("as") not in made:
            raise StickleError(f"{path}: refers to an array not stored before it")
        return made[data["as"]]
    if t == "generator":
        if not isinstance(fresh, np.random.Generator):
            raise StickleError(f"{path}: a generator where the strategy has none")
        state = data.get("state")
        if not isinstance(state, dict):
            raise StickleError(f"{path}: not a generator state")
        try:
            fresh.bit_generator.state = state
        except (TypeError, ValueError, KeyError) as e:
            raise StickleError(f"{path}: not a generator state ({e})") from None
        return fresh
    if t == "bool" and isinstance(v, bool):
        return v
    if t in ("float", "f8") and isinstance(v, str):
        try:
            x = float.fromhex(v)
        except ValueError:
            raise StickleError(f"{path}: not a float") from None
        return x if t == "float" else np.float64(x)
    if t in ("<i4", "<i8") and isinstance(v, int) and not isinstance(v, bool):
        return np.dtype(t).type(v)
    if t == "dict" and isinstance(v, dict):
        old = fresh if isinstance(fresh, dict) else {}
        return {k: _value(x, f"{path}[{k}]", old.get(k), made) for k, x in v.items()}
    if t in ("list", "tuple") and isinstance(v, list):
        seq = fresh if isinstance(fresh, list | tuple) else []
        items = [
            _value(x, f"{path}[{i}]", seq[i] if i < len(seq) else None, made)
            for i, x in enumerate(v)
        ]
        return items if t == "list" else tuple(items)
    raise StickleError(f"{path}: not a stored value (kind {t!r})")


def _array(data: dict, path: str, fresh: Any, made: dict[str, Any]) -> np.ndarray:
    dtype, shape = data.get("dtype"), data.get("shape")
    if (
        dtype not in DTYPES
        or not isinstance(shape, list)
        or not all(
            isinstance(n, int) and not isinstance(n, bool) and 0 <= n for n in shape
        )
    ):
        raise StickleError(f"{path}: not a stored array")
    size = np.dtype(dtype).itemsize * int(np.prod(shape))
    unpack = zlib.decompressobj()
    try:
        if "zlib" in data:
            packed = base64.b64decode(data["zlib"], validate=True)
            raw = unpack.decompress(packed, size + 1)
            if unpack.unconsumed_tail or not unpack.eof:
                raw = b""
        else:
            raw = base64.b64decode(data.get("b64", ""), validate=True)
    except (TypeError, ValueError, zlib.error):
        raise StickleError(f"{path}: its array's bytes are damaged") from None
    if len(raw) != size:
        raise StickleError(f"{path}: its array has {len(raw)} bytes, not {shape}")
    a = np.frombuffer(raw, dtype=dtype).reshape(tuple(shape))
    if (
        isinstance(fresh, np.ndarray)
        and fresh.shape == a.shape
        and fresh.dtype == a.dtype.newbyteorder("=")
        and fresh.flags.writeable
    ):
        np.copyto(fresh, a)
        out = fresh
    else:
        out = a.astype(a.dtype.newbyteorder("="))
    made[path] = out
    return out


def from_plain(root: Any, data: Any) -> None:
    """Set every value of the pyribs objects under `root` (built with the
    settings of the objects `data` was taken from) to `data`'s."""
    if not isinstance(data, dict):
        raise StickleError("its pyribs state is not an object")
    objects = _objects(root)
    made: dict[str, Any] = {}
    for where, stored in data.items():
        path, _, name = where.rpartition(".")
        if path not in objects or name not in vars(objects[path]):
            raise StickleError(f"its pyribs state holds {where}, which pyribs lacks")
        obj = objects[path]
        value = _value(stored, where, vars(obj).get(name), made)
        object.__setattr__(obj, name, value)
    for path, obj in objects.items():
        for name, _ in _values(obj):
            if f"{path}.{name}" not in data:
                raise StickleError(f"its pyribs state lacks {path}.{name}")
