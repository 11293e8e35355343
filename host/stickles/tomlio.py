"""Strict TOML tables into frozen dataclasses: unknown and missing keys and
wrong types fail.

Each error names the file and the key, in one line, as a `StickleError`.
"""

import dataclasses
import functools
import tomllib
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import StickleError

MAX_FILE_BYTES = 16 * 2**20  # configuration files are a few kB
MAX_DEPTH = 32  # a body, world, experiment, sweep or claims file nests a few deep


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file (UTF-8, at most MAX_FILE_BYTES), turning a missing or
    unreadable file, bad bytes and syntax errors into one clear line."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise StickleError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise StickleError(f"{path}: is a folder, not a TOML file") from None
    except OSError as e:
        raise StickleError(f"{path}: cannot read it ({e.strerror})") from None
    if len(data) > MAX_FILE_BYTES:
        raise StickleError(
            f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB, not a config file"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise StickleError(
            f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start})"
        ) from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise StickleError(f"{path}: not valid TOML: {e}") from None
    except RecursionError:
        raise StickleError(f"{path}: not valid TOML: nested too deeply") from None
    deepest = _depth(table)
    if deepest > MAX_DEPTH:
        raise StickleError(
            f"{path}: tables and lists nested {deepest} deep (at most {MAX_DEPTH}"
            "), not a config file"
        )
    return table


def _depth(value: Any) -> int:
    """How deep tables and lists nest in `value` (a scalar: 0), without
    recursion."""
    deepest, todo = 0, [(value, 0)]
    while todo:
        v, d = todo.pop()
        deepest = max(deepest, d)
        if isinstance(v, dict):
            todo.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            todo.extend((x, d + 1) for x in v)
    return deepest


def _type_ok(value: Any, hint: Any) -> bool:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, h) for h in typing.get_args(hint))
    if hint is Any:
        return True
    if origin is dict:
        return isinstance(value, dict)
    if origin in (list, tuple):
        if not isinstance(value, list):
            return False
        args = typing.get_args(hint)
        if origin is tuple and args[-1] is not Ellipsis:  # a vector
            return len(value) == len(args) and all(map(_type_ok, value, args))
        return all(_type_ok(v, args[0]) for v in value)
    if hint is type(None):
        return value is None
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if origin is typing.Literal:
        return value in typing.get_args(hint)
    return isinstance(value, hint)


def _describe(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(h) for h in args)
    if origin is tuple and args[-1] is not Ellipsis:
        return f"a list of {len(args)} {_plural(args[0])}"
    if origin in (list, tuple):
        return f"a list of {_plural(args[0])}" if args[0] is not Any else "a list"
    if origin is dict:
        return "a table of key = value(s)"
    return {
        float: "a number",
        int: "an integer",
        bool: "true or false",
        str: "a string",
        type(None): "absent",
    }.get(hint, str(hint))


def _plural(hint: Any) -> str:
    return {float: "numbers", int: "integers", str: "strings"}.get(hint, str(hint))


def _converted(value: Any, hint: Any) -> Any:
    """A TOML value as the field holds it: an int as a float where the hint
    is float, a list as a tuple where it is a tuple."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        hint = next(h for h in typing.get_args(hint) if _type_ok(value, h))
        origin = typing.get_origin(hint)
    if hint is float:
        return float(value)
    if origin is tuple:
        args = typing.get_args(hint)
        hints = args if args[-1] is not Ellipsis else [args[0]] * len(value)
        return tuple(map(_converted, value, hints))
    return value


@functools.cache
def _fields(cls: type) -> tuple[dict[str, Any], frozenset[str], tuple[str, ...]]:
    """The type hints, the init field names and the required ones (without a
    default) of a dataclass."""
    fields = [f for f in dataclasses.fields(cls) if f.init]
    required = tuple(
        f.name
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    return typing.get_type_hints(cls), frozenset(f.name for f in fields), required


@dataclass(frozen=True)
class Keyed:
    """Where a table is, for errors that name the key first, as a body file's
    do: `place: key 'k': problem`. prefix names a value's key in the table
    (`dof 'knee': ` gives `key "dof 'knee': lo"`); table follows "unknown key"
    and "missing" (` in a dof`)."""

    place: str
    prefix: str = ""
    table: str = ""

    def error(self, key: str, problem: str) -> StickleError:
        """The one-line error of `key` (named as it is, without prefix)."""
        return StickleError(f"{self.place}: key {key!r}: {problem}")


def _unknown(where: str | Keyed, key: str, names: frozenset[str]) -> StickleError:
    known = f"(known: {', '.join(sorted(names))})"
    if isinstance(where, Keyed):
        return where.error(key, f"unknown key{where.table} {known}")
    return StickleError(f"{where}: unknown key {key!r} {known}")


def _missing(where: str | Keyed, key: str) -> StickleError:
    if isinstance(where, Keyed):
        return where.error(key, f"missing{where.table}")
    return StickleError(f"{where}: key {key!r} missing")


def _bad(where: str | Keyed, key: str, problem: str) -> StickleError:
    if isinstance(where, Keyed):
        return where.error(where.prefix + key, problem)
    return StickleError(f"{where}: key {key!r} {problem}")


def build(cls: type, table: dict[str, Any], where: str | Keyed) -> Any:
    """Build the frozen dataclass `cls` from `table`; `where` prefixes errors
    (`where: unknown key 'k'`, `where: key 'k' missing`, `where: key 'k'
    must be ...`), or a `Keyed` names the key first.

    Nested dataclass fields take sub-tables; a field without a default must
    be given; a tuple field takes a list (`tuple[float, float, float]`: a
    vector). After construction the class's `check()` (if any) returns a list
    of `(key, problem)` for values out of range (or keys that do not go
    together); the first is the error.
    """
    if not isinstance(table, dict):
        raise StickleError(f"{where}: expected a table, got {table!r}")
    hints, names, required = _fields(cls)
    unknown = sorted(set(table) - names)
    if unknown:
        raise _unknown(where, unknown[0], names)
    missing = [key for key in required if key not in table]
    if missing:
        raise _missing(where, missing[0])
    kwargs = {}
    for key, value in table.items():
        hint = hints[key]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            kwargs[key] = build(hint, value, f"{where}: [{key}]")
            continue
        if not _type_ok(value, hint):
            raise _bad(where, key, f"must be {_describe(hint)}, got {value!r}")
        kwargs[key] = _converted(value, hint)
    obj = cls(**kwargs)
    problems = obj.check() if hasattr(obj, "check") else []
    if problems:
        raise _bad(where, *problems[0])
    return obj


def to_table(obj: Any) -> dict[str, Any]:
    """The inverse of `build`: a plain dict (TOML/JSON-ready) of a dataclass."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        out[f.name] = to_table(value) if dataclasses.is_dataclass(value) else value
    return out


def dotted_items(table: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """A table's entries as (dotted key, value): `controller.ns = [...]`
    written without quotes is a sub-table in TOML."""
    out = []
    for key, value in table.items():
        if isinstance(value, dict):
            out.extend(dotted_items(value, f"{prefix}{key}."))
        else:
            out.append((prefix + key, value))
    return out


def dotted_get(table: Any, key: str) -> Any:
    """The value at a dotted key (`controller.ns`) of nested tables, None
    where a part is missing or not a table."""
    for part in key.split("."):
        table = table.get(part) if isinstance(table, dict) else None
    return table


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def dumps(table: dict[str, Any], prefix: str = "") -> str:
    """A table as TOML text (`tomllib.loads` reads it back equal): plain keys
    first, then each sub-table under its [header]; None values are left out
    (TOML has no null: a missing key means the default)."""
    plain = [
        f"{k} = {_toml_value(v)}"
        for k, v in table.items()
        if v is not None and not isinstance(v, dict)
    ]
    parts = ["\n".join(plain)] if plain else []
    for key, value in table.items():
        if isinstance(value, dict):
            parts.append(f"[{prefix}{key}]\n" + dumps(value, f"{prefix}{key}."))
    return "\n\n".join(p.rstrip("\n") for p in parts) + "\n"


def parse_value(text: str) -> Any:
    """A command line's value as TOML reads it (`4`, `0.5`, `true`,
    `[1, 2]`, `"x"`), else the text itself as a string (`torso-locked`)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignments(items: list[str], option: str) -> dict[str, Any]:
    """`KEY=VALUE` strings (dotted keys) into {key: value}; a missing `=` or
    an empty key fails naming the option and the item."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise StickleError(f"{option} takes KEY=VALUE, got {item!r}")
        out[key.strip()] = parse_value(value.strip())
    return out
