"""The stickle's geometry, read from a body file (docs/physics.md §1).

A body file lists bones; `load_body` builds its tables (tomlio.build: a
dataclass per table, unknown and missing keys refused) and derives the vertex
table that both engines use. Every error names the file, the bone and the key;
the ranges of lengths, masses, offsets and directions are in stickles.ranges.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .errors import StickleError
from .ranges import BONE, DOF, MAX_BONES, MIN_DIRECTION_NORM, problems
from .resources import resolve_named
from .tomlio import Keyed, build, read_toml

GROUPS = ("head", "left_arm", "right_arm", "left_leg", "right_leg")
AXES = {"x": 0, "y": 1, "z": 2}
Vector = tuple[float, float, float]


@dataclass(frozen=True)
class DofTable:
    """A [[bone.dof]] table as written (angles in degrees)."""

    name: str
    axis: Literal["x", "y", "z"]
    lo: float
    neutral: float
    hi: float
    group: str

    def check(self) -> list[tuple[str, str]]:
        out = problems(self, DOF)
        if self.group not in GROUPS:
            problem = f"must be one of {', '.join(GROUPS)}, got {self.group!r}"
            out.append(("group", problem))
        order = (
            ("lo", -180 <= self.lo),
            ("lo", self.lo <= self.neutral),
            ("hi", self.neutral <= self.hi),
            ("hi", self.hi <= 180),
        )
        bad = next((key for key, ok in order if not ok), None)
        if bad is not None:
            out.append(
                (
                    bad,
                    f"needs -180 <= lo <= neutral <= hi <= 180, got lo={self.lo:g}, "
                    f"neutral={self.neutral:g}, hi={self.hi:g}",
                )
            )
        return out


@dataclass(frozen=True)
class RootTable:
    """The root bone's [[bone]] table as written (no parent)."""

    name: str
    length: float  # m
    mass: float  # kg
    direction: Vector  # in the world's frame; normalised by the body

    def check(self) -> list[tuple[str, str]]:
        out = problems(self, {k: r for k, r in BONE.items() if k in vars(self)})
        norm = math.sqrt(sum(x * x for x in self.direction))
        if not out and norm < MIN_DIRECTION_NORM:
            problem = f"must have a length of at least {MIN_DIRECTION_NORM:g}"
            out.append(("direction", f"{problem}, got {norm:g}"))
        return out


@dataclass(frozen=True)
class BoneTable(RootTable):
    """A jointed bone's [[bone]] table as written: its [[bone.dof]] tables
    are built one by one, each named by its dof."""

    parent: str
    attach: Literal["start", "end"] = "end"
    offset: Vector = (0.0, 0.0, 0.0)
    dof: list[Any] = field(default_factory=list)

    def check(self) -> list[tuple[str, str]]:
        out = super().check()
        if not self.dof:
            out.append(("dof", "missing: a joint needs at least one dof"))
        return out


@dataclass(frozen=True)
class BodyTable:
    """A body file's top level as written."""

    bone: list[Any] | None = None
    name: str | None = None  # None: the file's stem

    def check(self) -> list[tuple[str, str]]:
        if not self.bone:
            return [("bone", "missing: a body needs [[bone]] tables")]
        if len(self.bone) > MAX_BONES:
            return [("bone", f"at most {MAX_BONES} bones, got {len(self.bone)}")]
        return []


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
        """Boolean (n_dof,) mask of the DOFs that belong to `groups`.

        Args:
            groups: Joint group names (`"left_leg"`, ...).
        """
        return np.array([d.group in groups for d in self.dofs], dtype=bool)


def _fail(path: Path, bone: str | None, key: str, problem: str) -> StickleError:
    """The one-line error of a body file's `key` (of bone `bone`)."""
    place = str(path) if bone is None else f"{path}: bone {bone!r}"
    return Keyed(place).error(key, problem)


def _dof(path: Path, bone_name: str, bone_index: int, table: Any) -> Dof:
    if not isinstance(table, dict):
        raise _fail(path, bone_name, "dof", f"each dof must be a table, got {table!r}")
    name = table.get("name")
    prefix = f"dof {name!r}: " if isinstance(name, str) else ""
    where = Keyed(f"{path}: bone {bone_name!r}", prefix, " in a dof")
    d = build(DofTable, table, where)
    return Dof(d.name, bone_index, AXES[d.axis], d.lo, d.neutral, d.hi, d.group)


def _parent_first(path: Path, raw: list[dict[str, Any]]) -> list[dict[str, Any]]:
    names = [b["name"] for b in raw]
    for name in names:
        if names.count(name) > 1:
            raise _fail(path, name, "name", "appears more than once")
    roots = [b["name"] for b in raw if "parent" not in b]
    if len(roots) != 1:
        raise StickleError(
            f"{path}: needs exactly one root bone (without a parent), "
            f"found {roots or 'none'}"
        )
    for b in raw:
        if "parent" in b and b["parent"] not in names:
            raise _fail(path, b["name"], "parent", f"unknown bone {b['parent']!r}")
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
            cycle = f"the parents form a cycle among {', '.join(stuck)}"
            raise _fail(path, stuck[0], "parent", cycle)
        order.append(ready[0])
        placed.add(ready[0]["name"])
    return order


def parse_body(table: dict[str, Any], path: Path) -> Body:
    """Build a parsed body file's tables (tomlio.build) and derive its
    vertex table.

    Args:
        table: The body file as `tomllib` reads it.
        path: Where it came from, for the errors.

    Returns:
        The body, checked (a bad table raises `StickleError` naming the key).
    """
    top = build(BodyTable, table, Keyed(str(path)))
    for i, b in enumerate(top.bone):
        if not isinstance(b, dict):
            raise _fail(path, None, "bone", f"entry {i} is not a table")
        if not isinstance(b.get("name"), str):
            raise _fail(path, f"#{i + 1}", "name", "missing or not a string")
    bones: list[Bone] = []
    dofs: list[Dof] = []
    vertex_names = []
    index: dict[str, int] = {}
    for raw in _parent_first(path, top.bone):
        name, root = raw["name"], "parent" not in raw
        where = Keyed(f"{path}: bone {name!r}", table=" for the root bone" * root)
        b = build(RootTable if root else BoneTable, raw, where)
        norm = math.sqrt(sum(x * x for x in b.direction))
        direction = tuple(x / norm for x in b.direction)
        bi = len(bones)
        if isinstance(b, BoneTable):
            parent, attach, offset = index[b.parent], b.attach, b.offset
            base = bones[parent].start if attach == "start" else bones[parent].end
            if any(offset):
                vertex_names.append(f"{name}.start")
            start = len(vertex_names) - 1 if any(offset) else base
            dofs.extend(_dof(path, name, bi, d) for d in b.dof)
        else:
            vertex_names.append(f"{name}.start")
            parent, attach, offset, base, start = -1, "start", (0.0, 0.0, 0.0), -1, 0
        vertex_names.append(f"{name}.end")
        end = len(vertex_names) - 1
        bones.append(
            Bone(
                name,
                parent,
                b.length,
                b.mass,
                attach,
                offset,
                direction,
                start,
                end,
                base,
            )
        )
        index[name] = bi
    if not dofs:
        raise _fail(
            path,
            None,
            "bone",
            f"a body of {len(bones)} bone has nothing to move: it needs a second "
            "bone, jointed to the root by at least one dof",
        )
    dof_names = [d.name for d in dofs]
    for d in dofs:
        if dof_names.count(d.name) > 1:
            bone = bones[d.bone].name
            raise _fail(path, bone, f"dof {d.name!r}", "name appears twice")
    name = path.stem if top.name is None else top.name
    return Body(name, tuple(bones), tuple(dofs), tuple(vertex_names))


def load_body(name_or_path: str | Path) -> Body:
    """A shipped body by name (`stickle`, `long-limbs`, ...) or a TOML file.

    Args:
        name_or_path: A shipped body's name, or the path of a `.toml` body file.

    Returns:
        The body, checked (a bad file raises `StickleError` naming the key).
    """
    path = resolve_named("bodies", name_or_path)
    return parse_body(read_toml(path), path)
