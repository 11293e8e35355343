"""A sweep file (`configs/sweeps/*.toml`) expanded into one `RunPlan` per grid
cell and seed, every cell validated before any work starts.

    name = "paper"                  # default: the file's name without .toml
    base = "paper"                  # an experiment name or .toml file, or [base]
    seeds = 5                       # seeds 0..4, or a list such as [0, 7, 9]
    generations = 30                # per run (default: the base experiment's)
    # frames = 120                  # shorten every world to this many frames
    # populations = false           # keep every generation's whole population
    [axes]
    "controller.ns" = [2, 3, 4, 15] # any dotted experiment key
    world = ["rotating", "torso-locked"]
    "world.max_joint_speed" = [2, 4] # or a field of the cell's world

An axis `world.KEY` replaces one field of each cell's resolved world (after
`world` names it), so one sweep can vary the physics without world files.

The grid is every combination of the axes' values (the first axis varies
slowest). A run's id is a hash of the sweep's id and the run's resolved
configuration (its cell and seed included), so a restarted sweep recognises
the runs it has finished.
"""

import dataclasses
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from .. import ranges
from ..config import Experiment, Precision, Setup, resolve, with_overrides
from ..engines import default_precision
from ..errors import StickleError
from ..labels import cell_label
from ..limits import check_frames, check_runs
from ..resources import resolve_named
from ..tomlio import build, dotted_items, read_toml, to_table
from ..world import World

TOP_KEYS = ("name", "base", "axes", "seeds", "generations", "frames", "populations")


@dataclass(frozen=True)
class SweepSpec:
    """A sweep, resolved: the JSON of this is what the sweep's id hashes."""

    name: str
    base: dict[str, Any] = field(default_factory=lambda: to_table(Experiment()))
    axes: tuple[tuple[str, tuple[Any, ...]], ...] = ()  # (dotted key, values)
    seeds: tuple[int, ...] = (0,)
    generations: int = 30  # per run; an axis on "generations" overrides it
    frames: int | None = None  # None: each world's own length (15 s at 60 fps)
    populations: bool = False  # False: each generation's best genome only

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str, what: str) -> "SweepSpec":
        """The inverse of `to_json`; damaged text is one StickleError naming
        `what` (the file and the sweep)."""
        try:
            d = json.loads(text)
            axes = tuple((str(key), tuple(values)) for key, values in d.pop("axes"))
            return cls(axes=axes, seeds=tuple(d.pop("seeds")), **d)
        except (ValueError, KeyError, TypeError, AttributeError, RecursionError):
            raise StickleError(
                f"{what}: its stored sweep specification is damaged"
            ) from None

    @functools.cached_property
    def sweep_id(self) -> str:
        digest = hashlib.sha256(self.to_json().encode()).hexdigest()
        return f"{self.name}-{digest[:10]}"

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for _, v in self.axes) * len(self.seeds)

    def cells(self) -> list[dict[str, Any]]:
        """Every combination of the axes' values, as {dotted key: value}."""
        keys = [key for key, _ in self.axes]
        return [
            dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(v for _, v in self.axes))
        ]


@dataclass(frozen=True)
class RunPlan:
    """One run of a sweep: its id, its grid cell, its seed and its setup."""

    run_id: str
    name: str
    cell: dict[str, Any]
    seed: int
    setup: Setup


@dataclass(frozen=True)
class Sweep:
    """A validated sweep and its runs (cell by cell, seeds innermost)."""

    spec: SweepSpec
    runs: tuple[RunPlan, ...]

    @property
    def sweep_id(self) -> str:
        return self.spec.sweep_id


WORLD_PREFIX = "world."


def _split(cell: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A cell's experiment keys and its world fields (`world.KEY` axes)."""
    exp = {k: v for k, v in cell.items() if not k.startswith(WORLD_PREFIX)}
    world = {
        k[len(WORLD_PREFIX) :]: v for k, v in cell.items() if k.startswith(WORLD_PREFIX)
    }
    return exp, world


def _with_world(setup: Setup, fields: dict[str, Any], where: str) -> Setup:
    """`setup` with `fields` of its world replaced, checked as a world file is."""
    if not fields:
        return setup
    known = [f.name for f in dataclasses.fields(World) if f.name != "name"]
    for key in fields:
        if key not in known:
            raise StickleError(
                f"{where}: unknown world key {key!r} (known: {', '.join(known)})"
            )
    world = build(World, {**to_table(setup.world), **fields}, where)
    return dataclasses.replace(setup, world=world)


def _int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _base(value: Any, where: str) -> Experiment:
    if isinstance(value, dict):
        return build(Experiment, value, f"{where}: [base]")
    if isinstance(value, str):
        path = resolve_named("experiments", value)
        return build(Experiment, read_toml(path), str(path))
    raise StickleError(
        f"{where}: key 'base' must be an experiment name or file, "
        f"or a table, got {value!r}"
    )


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if _int(value):
        problem = ranges.SWEEP_SEEDS.problem(value)
        if problem is not None:
            raise StickleError(f"{where}: key 'seeds' {problem}")
        return tuple(range(value))
    if not isinstance(value, list) or not value:
        raise StickleError(
            f"{where}: key 'seeds' must be a count or a non-empty "
            f"list of seeds, got {value!r}"
        )
    for s in value:
        if not _int(s) or ranges.SEED.problem(s) is not None:
            raise StickleError(
                f"{where}: key 'seeds': {s!r} is not a seed "
                f"(an integer {ranges.SEED.text})"
            )
    if len(set(value)) != len(value):
        raise StickleError(f"{where}: key 'seeds' lists a seed twice")
    return tuple(value)


def _positive(table: dict[str, Any], key: str, where: str) -> int | None:
    value = table.get(key)
    if value is not None and (not _int(value) or value < 1):
        raise StickleError(
            f"{where}: key {key!r} must be an integer >= 1, got {value!r}"
        )
    return value


def _raw_axes(table: Any, where: str) -> list[tuple[str, list[Any]]]:
    """The [axes] entries as (dotted key, values), their shape checked but
    not yet their values."""
    if not isinstance(table, dict):
        raise StickleError(f"{where}: [axes] must be a table of lists, got {table!r}")
    out = []
    for key, values in dotted_items(table):
        if key == "seed":
            raise StickleError(
                f"{where}: axis 'seed': give the seeds with the top-level key 'seeds'"
            )
        if not isinstance(values, list) or not values:
            raise StickleError(
                f"{where}: axis {key!r} must be a non-empty list of "
                f"values, got {values!r}"
            )
        out.append((key, values))
    return out


def _as_number(value: Any) -> Any:
    """A value with every number a float (4 and 4.0 compare equal), lists and
    tables through; booleans and text as they are."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, list):
        return [_as_number(v) for v in value]
    if isinstance(value, dict):
        return {k: _as_number(v) for k, v in value.items()}
    return value


def _axes(
    raw: list[tuple[str, list[Any]]], base: Experiment, where: str, loaded: dict
) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """Every value of every axis checked once against the base experiment."""
    out = []
    for key, values in raw:
        seen: dict[str, Any] = {}
        for value in values:
            text = json.dumps(_as_number(value), sort_keys=True, default=str)
            if text in seen:
                same = (
                    ""
                    if seen[text] == value and type(seen[text]) is type(value)
                    else f" ({seen[text]!r} and {value!r} are one value)"
                )
                raise StickleError(
                    f"{where}: axis {key!r}: value {value!r} is listed twice{same}"
                )
            seen[text] = value
            at = f"{where}: axis {key!r} value {value!r}"
            if key.startswith(WORLD_PREFIX):
                setup = resolve(base, at, loaded=loaded)
                _with_world(setup, {key[len(WORLD_PREFIX) :]: value}, at)
            else:
                with_overrides(base, {key: value}, at, loaded)
        out.append((key, tuple(values)))
    return tuple(out)


def _seed_count(value: Any) -> int:
    """How many seeds `seeds` asks for (1 where it is malformed: its check
    comes later and says why)."""
    if _int(value):
        return max(value, 1)
    return len(value) if isinstance(value, list) and value else 1


def parse_sweep(table: dict[str, Any], where: str, name: str) -> Sweep:
    """A sweep from a parsed sweep file; every error is one line naming
    `where` and the key, or the axis and value, or the grid cell.

    Args:
        table: The sweep file as `tomllib` reads it.
        where: Where it came from, for the errors.
        name: The sweep's name unless the table gives one.
    """
    unknown = sorted(set(table) - set(TOP_KEYS))
    if unknown:
        raise StickleError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(TOP_KEYS)})"
        )
    name = table.get("name", name)
    if not isinstance(name, str) or not name:
        raise StickleError(f"{where}: key 'name' must be a non-empty string")
    base = _base(table["base"], where) if "base" in table else Experiment()
    generations = _positive(table, "generations", where) or base.generations
    frames = _positive(table, "frames", where)
    populations = table.get("populations", False)
    if not isinstance(populations, bool):
        raise StickleError(
            f"{where}: key 'populations' must be true or false, got {populations!r}"
        )
    base = dataclasses.replace(base, generations=generations)
    raw = _raw_axes(table.get("axes", {}), where)
    cells = math.prod(len(values) for _, values in raw)
    check_runs(cells * _seed_count(table.get("seeds", 1)), where)
    if frames is not None:
        check_frames(frames, f"{where}: key 'frames'")
    loaded: dict = {}
    spec = SweepSpec(
        name=name,
        base=to_table(base),
        axes=_axes(raw, base, where, loaded),
        seeds=_seeds(table.get("seeds", 1), where),
        generations=generations,
        frames=frames,
        populations=populations,
    )
    return Sweep(spec, expand(spec, where, loaded))


def expand(
    spec: SweepSpec, where: str = "sweep", loaded: dict | None = None
) -> tuple[RunPlan, ...]:
    """The runs of a sweep, each cell validated and resolved (bodies and worlds
    loaded once per name, into `loaded` (see config.resolve), the engine's
    default precision filled in); the number of runs and each cell's frames
    are checked against stickles.limits's caps first."""
    check_runs(spec.n_runs, where)
    loaded = {} if loaded is None else loaded
    base = build(Experiment, spec.base, f"{where}: [base]")
    sweep_id = spec.sweep_id
    runs = []
    for cell in spec.cells():
        label = cell_label(cell)
        cell_where = f"{where}: cell {label}"
        exp_keys, world_keys = _split(cell)
        exp = with_overrides(base, exp_keys, cell_where, loaded)
        if exp.precision is None:
            precision = cast(Precision, default_precision(exp.engine))
            exp = dataclasses.replace(exp, precision=precision)
        setup = _with_world(
            resolve(exp, cell_where, loaded=loaded), world_keys, cell_where
        )
        if spec.frames is not None:
            setup = dataclasses.replace(
                setup, world=setup.world.with_frames(spec.frames)
            )
        check_frames(setup.world.frames, cell_where)
        for seed in spec.seeds:
            run = dataclasses.replace(
                setup, experiment=dataclasses.replace(exp, seed=seed)
            )
            digest = hashlib.sha256(f"{sweep_id}\n{run.to_json()}".encode())
            runs.append(
                RunPlan(
                    digest.hexdigest()[:20],
                    f"{spec.name}/{label}/s{seed}",
                    cell,
                    seed,
                    run,
                )
            )
    return tuple(runs)


def load_sweep(path: str | Path) -> Sweep:
    """A sweep file by path or shipped name (`paper`, `smoke`, ...).

    Args:
        path: A shipped sweep's name or the path of a `.toml` sweep file.
    """
    file = resolve_named("sweeps", path)
    table = read_toml(file)
    return parse_sweep(table, str(file), file.stem)
