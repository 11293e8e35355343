"""The stickle's geometry, read from a body file (docs/physics.md §1).

A body file lists bones; `load_body` validates it and derives the vertex table
that both engines use. Every error names the file, the bone and the key; the
ranges of lengths, masses, offsets and directions are in stickles.ranges.
"""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .errors import StickleError
from .ranges import BONE, MAX_BONES, MIN_DIRECTION_NORM, Range
from .resources import resolve_named
from .tomlio import read_toml

GROUPS = ("head", "left_arm", "right_arm", "left_leg", "right_leg")
AXES = {"x": 0, "y": 1, "z": 2}
_BONE_KEYS = {
    "name",
    "parent",
    "length",
    "mass",
    "attach",
    "offset",
    "direction",
    "dof",
}
_ROOT_KEYS = {"name", "length", "mass", "direction"}
_DOF_KEYS = {"name", "axis", "lo", "neutral", "hi", "group"}


@dataclass(frozen=True)
class Dof:
    """One rotational degree of freedom of a joint (angles in degrees)."""

    name: str
    bone: int  # index of the bone whose joint this is
    axis: int  # 0, 1, 2 for x, y, z of the parent's frame
    lo: float
    neutral: float
    hi: float
    group: str  # limb group, swapped whole by crossover


@dataclass(frozen=True)
class Bone:
    """A rigid bone; `parent` is -1 for the root (the torso)."""

    name: str
    parent: int
    length: float  # m
    mass: float  # kg
    attach: str  # "start" or "end" of the parent
    offset: tuple[float, float, float]  # in the parent's frame, m
    direction: tuple[float, float, float]  # unit, in the parent's frame
    start: int  # vertex index of the start point
    end: int  # vertex index of the end point
    base: int  # parent's vertex the attachment is measured from (-1 for root)


@dataclass(frozen=True)
class Body:
    """A validated body: bones in parent-first order, DOFs in joint order."""

    name: str
    bones: tuple[Bone, ...]
    dofs: tuple[Dof, ...]
    vertex_names: tuple[str, ...]

    @property
    def n_dof(self) -> int:
        return len(self.dofs)

    @property
    def n_vertices(self) -> int:
        return len(self.vertex_names)

    def segments(self) -> list[tuple[int, int]]:
        """Vertex pairs to draw: every bone plus the rigid offset connectors."""
        out = []
        for b in self.bones:
            if b.base >= 0 and b.base != b.start:
                out.append((b.base, b.start))
            out.append((b.start, b.end))
        return out

    def group_mask(self, groups: tuple[str, ...]) -> np.ndarray:
        """Boolean (n_dof,) mask of the DOFs that belong to `groups`."""
        return np.array([d.group in groups for d in self.dofs], dtype=bool)


def _fail(path: Path, bone: str | None, key: str | None, problem: str) -> NoReturn:
    where = str(path)
    if bone is not None:
        where += f": bone {bone!r}"
    if key is not None:
        where += f": key {key!r}"
    raise StickleError(f"{where}: {problem}")


def _number(path, bone, key, value, allowed: Range | None = None) -> float:
    """A finite number, within `allowed` (stickles.ranges) if given."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        _fail(path, bone, key, f"must be a number, got {value!r}")
    if allowed is None:
        allowed = Range(-math.inf, math.inf)
    problem = allowed.problem(float(value) if isinstance(value, float) else value)
    if problem is not None:
        _fail(path, bone, key, problem)
    return float(value)


def _vector(path, bone, key, value, unit=False) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        _fail(path, bone, key, f"must be a list of 3 numbers, got {value!r}")
    v = tuple(_number(path, bone, key, x, BONE[key]) for x in value)
    if unit:
        n = math.sqrt(sum(x * x for x in v))
        if n < MIN_DIRECTION_NORM:
            _fail(
                path,
                bone,
                key,
                f"must have a length of at least {MIN_DIRECTION_NORM:g}, got {n:g}",
            )
        v = tuple(x / n for x in v)
    return v  # type: ignore[return-value]  # three, checked above


def _check_keys(path, bone, table, allowed, required, what="") -> None:
    for key in table:
        if key not in allowed:
            _fail(
                path,
                bone,
                key,
                f"unknown key{what} (known: {', '.join(sorted(allowed))})",
            )
    for key in sorted(required):
        if key not in table:
            _fail(path, bone, key, f"missing{what}")


def _parse_dof(path, bone_name, bone_index, table) -> Dof:
    if not isinstance(table, dict):
        _fail(path, bone_name, "dof", f"each dof must be a table, got {table!r}")
    _check_keys(path, bone_name, table, _DOF_KEYS, _DOF_KEYS, " in a dof")
    name = table["name"]
    if not isinstance(name, str):
        _fail(path, bone_name, "dof.name", f"must be a string, got {name!r}")
    axis = table["axis"]
    if not isinstance(axis, str) or axis not in AXES:
        _fail(
            path, bone_name, f"dof {name!r}: axis", f"must be x, y or z, got {axis!r}"
        )
    group = table["group"]
    if group not in GROUPS:
        _fail(
            path,
            bone_name,
            f"dof {name!r}: group",
            f"must be one of {', '.join(GROUPS)}, got {group!r}",
        )
    lo, neutral, hi = (
        _number(path, bone_name, f"dof {name!r}: {k}", table[k])
        for k in ("lo", "neutral", "hi")
    )
    order = (
        ("lo", -180 <= lo),
        ("lo", lo <= neutral),
        ("hi", neutral <= hi),
        ("hi", hi <= 180),
    )
    bad = next((key for key, ok in order if not ok), None)
    if bad is not None:
        _fail(
            path,
            bone_name,
            f"dof {name!r}: {bad}",
            f"needs -180 <= lo <= neutral <= hi <= 180, got lo={lo:g}, "
            f"neutral={neutral:g}, hi={hi:g}",
        )
    return Dof(name, bone_index, AXES[axis], lo, neutral, hi, group)


def _parent_first(path: Path, raw: list[dict[str, Any]]) -> list[dict[str, Any]]:
    names = [b["name"] for b in raw]
    for name in names:
        if names.count(name) > 1:
            _fail(path, name, "name", "appears more than once")
    roots = [b["name"] for b in raw if "parent" not in b]
    if len(roots) != 1:
        _fail(
            path,
            None,
            None,
            f"needs exactly one root bone (without a parent), found {roots or 'none'}",
        )
    for b in raw:
        if "parent" in b and b["parent"] not in names:
            _fail(path, b["name"], "parent", f"unknown bone {b['parent']!r}")
    order: list[dict[str, Any]] = []
    placed = set()
    while len(order) < len(raw):
        ready = [
            b
            for b in raw
            if b["name"] not in placed and ("parent" not in b or b["parent"] in placed)
        ]
        if not ready:
            stuck = [b["name"] for b in raw if b["name"] not in placed]
            _fail(
                path,
                stuck[0],
                "parent",
                f"the parents form a cycle among {', '.join(stuck)}",
            )
        order.append(ready[0])
        placed.add(ready[0]["name"])
    return order


def parse_body(table: dict[str, Any], path: Path) -> Body:
    """Validate a parsed body file and derive its vertex table."""
    for key in table:
        if key not in ("name", "bone"):
            _fail(path, None, key, "unknown key (known: bone, name)")
    raw = table.get("bone")
    if not isinstance(raw, list) or not raw:
        _fail(path, None, "bone", "missing: a body needs [[bone]] tables")
    if len(raw) > MAX_BONES:
        _fail(path, None, "bone", f"at most {MAX_BONES} bones, got {len(raw)}")
    for i, b in enumerate(raw):
        if not isinstance(b, dict):
            _fail(path, None, "bone", f"entry {i} is not a table")
        if not isinstance(b.get("name"), str):
            _fail(path, f"#{i + 1}", "name", "missing or not a string")
    bones: list[Bone] = []
    dofs: list[Dof] = []
    vertex_names = []
    index: dict[str, int] = {}
    for b in _parent_first(path, raw):
        name = b["name"]
        root = "parent" not in b
        if root:
            _check_keys(
                path, name, b, _ROOT_KEYS, _ROOT_KEYS - {"name"}, " for the root bone"
            )
        else:
            _check_keys(
                path, name, b, _BONE_KEYS, {"parent", "length", "mass", "direction"}
            )
        length = _number(path, name, "length", b["length"], BONE["length"])
        mass = _number(path, name, "mass", b["mass"], BONE["mass"])
        direction = _vector(path, name, "direction", b["direction"], unit=True)
        bi = len(bones)
        if root:
            vertex_names.append(f"{name}.start")
            parent, attach, offset, base, start = -1, "start", (0.0, 0.0, 0.0), -1, 0
        else:
            parent = index[b["parent"]]
            attach = b.get("attach", "end")
            if attach not in ("start", "end"):
                _fail(path, name, "attach", f"must be 'start' or 'end', got {attach!r}")
            offset = _vector(path, name, "offset", b.get("offset", [0, 0, 0]))
            pb = bones[parent]
            base = pb.start if attach == "start" else pb.end
            if any(offset):
                vertex_names.append(f"{name}.start")
                start = len(vertex_names) - 1
            else:
                start = base
        raw_dofs = b.get("dof", [])
        if not isinstance(raw_dofs, list):
            _fail(path, name, "dof", "must be [[bone.dof]] tables")
        if not root and not raw_dofs:
            _fail(path, name, "dof", "missing: a joint needs at least one dof")
        dofs.extend(_parse_dof(path, name, bi, d) for d in raw_dofs)
        vertex_names.append(f"{name}.end")
        bones.append(
            Bone(
                name,
                parent,
                length,
                mass,
                attach,
                offset,
                direction,
                start,
                len(vertex_names) - 1,
                base,
            )
        )
        index[name] = bi
    if not dofs:
        _fail(
            path,
            None,
            "bone",
            f"a body of {len(bones)} bone has nothing to move: it needs a second "
            "bone, jointed to the root by at least one dof",
        )
    dof_names = [d.name for d in dofs]
    for d in dofs:
        if dof_names.count(d.name) > 1:
            _fail(path, bones[d.bone].name, f"dof {d.name!r}", "name appears twice")
    name = table.get("name", path.stem)
    if not isinstance(name, str):
        _fail(path, None, "name", f"must be a string, got {name!r}")
    return Body(name, tuple(bones), tuple(dofs), tuple(vertex_names))


def load_body(name_or_path: str | Path) -> Body:
    """A shipped body by name (`stickle`, `long-limbs`, ...) or a TOML file."""
    path = resolve_named("bodies", name_or_path)
    return parse_body(read_toml(path), path)
