"""An experiment: which body in which world, the controller's size and the GA's
numbers, read from a TOML file (`configs/experiments/*.toml`) or built from
defaults, with command-line style overrides.

Every error is one `StickleError` line naming the file (or "command line") and
the key. The body and world names are resolved when an experiment is loaded, so
a bad name fails before any work starts.
"""

import copy
import dataclasses
import difflib
import functools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from . import ranges
from .body import Body, parse_body
from .engines import DEFAULT_ENGINE, ENGINES
from .errors import StickleError
from .ranges import problems
from .resources import resolve_named
from .results.values import json_object
from .strategies.budget import first_population, planned_generations
from .strategies.options import CMAES, GA, QD, External, OpenAIES
from .strategies.registry import DEFAULT_STRATEGY, EXTERNAL, STRATEGIES
from .tomlio import build, read_toml, to_table
from .world import World, load_world, world_table

Precision = Literal["float32", "float64"]


@dataclass(frozen=True)
class Controller:
    """The sum-of-sines controller of every joint (docs/physics.md §2)."""

    ns: int = 3  # paper: NS=3 runs ("NS means number of sines per joint")

    def check(self) -> list[tuple[str, str]]:
        return problems(self, ranges.CONTROLLER)


@dataclass(frozen=True)
class Experiment:
    """One run's configuration (the top level of an experiment file)."""

    body: str = "stickle"  # a shipped body name or a .toml path
    world: str = "rotating"  # a shipped world name or a .toml path
    seed: int = 0
    generations: int = 30
    evaluations: int | None = None  # a budget in stickles: replaces generations
    strategy: str = DEFAULT_STRATEGY  # a name of strategies.registry.STRATEGIES
    # (or EXTERNAL: a stored run that an outside optimiser drove)
    engine: str = DEFAULT_ENGINE
    precision: Precision | None = None  # None: the engine's default
    controller: Controller = field(default_factory=Controller)
    # each strategy's options, under its registry entry's `key`
    ga: GA = field(default_factory=GA)
    cma_es: CMAES = field(default_factory=CMAES)
    openai_es: OpenAIES = field(default_factory=OpenAIES)
    qd: QD = field(default_factory=QD)
    # an outside optimiser's run (strategy "external", stickles.Recorder)
    external: External = field(default_factory=External)

    def check(self) -> list[tuple[str, str]]:
        out = problems(self, ranges.EXPERIMENT)
        if self.strategy not in STRATEGIES and self.strategy != EXTERNAL:
            out.append(
                (
                    "strategy",
                    f"must be one of {', '.join(STRATEGIES)}, got {self.strategy!r}",
                )
            )
        elif self.evaluations is not None and planned_generations(self) < 1:
            out.append(
                (
                    "evaluations",
                    f"must be >= the {first_population(self)} stickles of "
                    f"generation 0, got {self.evaluations}",
                )
            )
        elif self.evaluations is not None:
            n = planned_generations(self)  # within the range of `generations`
            too_many = ranges.EXPERIMENT["generations"].problem(n)
            if too_many is not None:
                out.append(
                    ("evaluations", f"allows {n} generations; generations {too_many}")
                )
        if self.engine not in ENGINES:
            out.append(
                ("engine", f"must be one of {', '.join(ENGINES)}, got {self.engine!r}")
            )
        return out

    @property
    def total_generations(self) -> int:
        """The generations this run makes: `generations`, or as many as the
        `evaluations` budget allows (stickles.strategies.budget)."""
        return planned_generations(self)


@dataclass(frozen=True)
class Setup:
    """An experiment with its body and world loaded.

    body_table is the body file as parsed (JSON-able), kept so that a stored
    run can be rebuilt without the files it came from. `dataclasses.replace`
    may swap the world (e.g. `world.with_frames(60)` for short runs).
    """

    experiment: Experiment
    body: Body
    world: World
    body_table: dict[str, Any]

    def to_json(self) -> str:
        """The resolved configuration as one JSON object: experiment, body
        (in the body file's format) and world."""
        return self._json

    @functools.cached_property
    def _json(self) -> str:
        return json.dumps(
            {
                "experiment": to_table(self.experiment),
                "body": self.body_table,
                "world": world_table(self.world),
            },
            sort_keys=True,
        )

    @classmethod
    def from_json(
        cls, text: str, where: str = "stored config", cache: dict | None = None
    ) -> "Setup":
        """The inverse of `to_json` (needs no body or world file).

        cache: a dict shared by many calls, so that equal bodies and worlds
        are parsed once and are one object.
        """
        data = loads_config(text, where)
        exp = build(Experiment, data["experiment"], where)
        cache = {} if cache is None else cache
        key = ("body", json.dumps(data["body"], sort_keys=True))
        if key not in cache:
            cache[key] = parse_body(data["body"], Path(f"{where}: body"))
        wkey = ("world", json.dumps(data["world"], sort_keys=True))
        if wkey not in cache:
            cache[wkey] = build(World, data["world"], f"{where}: world")
        return cls(exp, cache[key], cache[wkey], data["body"])


def loads_config(text: str, where: str = "stored config") -> dict[str, Any]:
    """A stored configuration's JSON text (`Setup.to_json`) as a dict with
    its "experiment", "body" and "world" objects; damaged text is one
    StickleError naming `where`."""
    data = json_object(text, f"{where}: its configuration")
    if not all(isinstance(data.get(k), dict) for k in ("experiment", "body", "world")):
        raise StickleError(
            f"{where}: its configuration is not an object holding 'experiment', "
            "'body' and 'world' objects"
        )
    return data


def _load_body(name: str) -> tuple[Body, dict[str, Any]]:
    path = resolve_named("bodies", name)
    table = read_toml(path)
    body = parse_body(table, path)
    table = {**table, "name": body.name}
    return body, table


def resolve(
    exp: Experiment,
    where: str = "experiment",
    world_where: str | None = None,
    loaded: dict | None = None,
) -> Setup:
    """Load the experiment's body and world; a bad name fails naming the key.

    where: the source named in errors (world_where, if given, for the world).
    loaded: a cache of bodies and worlds by name, filled as they are read
    (a sweep reads each file once, however many cells name it).
    """
    loaded = {} if loaded is None else loaded
    try:
        if ("body", exp.body) not in loaded:
            loaded["body", exp.body] = _load_body(exp.body)
        body, body_table = loaded["body", exp.body]
    except StickleError as e:
        raise StickleError(f"{where}: key 'body': {e}") from None
    try:
        if ("world", exp.world) not in loaded:
            loaded["world", exp.world] = load_world(exp.world)
        world = loaded["world", exp.world]
    except StickleError as e:
        raise StickleError(f"{world_where or where}: key 'world': {e}") from None
    return Setup(exp, body, world, body_table)


def _known_keys(cls: type, prefix: str = "") -> list[str]:
    keys = []
    for f in dataclasses.fields(cls):
        if isinstance(f.type, type) and dataclasses.is_dataclass(f.type):
            keys.extend(_known_keys(f.type, f"{prefix}{f.name}."))
        else:
            keys.append(prefix + f.name)
    return keys


def _apply(exp: Experiment, overrides: dict[str, Any], where: str) -> Experiment:
    table = copy.deepcopy(to_table(exp))
    known = _known_keys(Experiment)
    for key, value in overrides.items():
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = (
                f"did you mean {close[0]!r}?" if close else f"known: {', '.join(known)}"
            )
            raise StickleError(f"{where}: unknown key {key!r} ({hint})")
        *parents, leaf = key.split(".")
        sub = table
        for p in parents:
            sub = sub[p]
        sub[leaf] = value
    return build(Experiment, table, where)


def with_overrides(
    exp: Experiment,
    overrides: dict[str, Any],
    where: str = "command line",
    loaded: dict | None = None,
) -> Experiment:
    """`exp` with dotted keys replaced, validated as a file is, names resolved.

    overrides: e.g. {"controller.ns": 4, "world": "torso-locked"}; an unknown
    key, a wrong type or a value out of range fails naming the key. loaded:
    see `resolve`.
    """
    out = _apply(exp, overrides, where)
    resolve(out, where, loaded=loaded)
    return out


def load_experiment(
    path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> Setup:
    """An experiment file with dotted-key overrides applied, resolved to a
    `Setup` (its body and world loaded).

    Args:
        path: A shipped name (`paper`), a `.toml` path, or None: the defaults.
        overrides: Dotted keys and values, e.g. `{"controller.ns": 4, "world":
            "torso-locked"}`; an unknown key is refused, naming the nearest.
    """
    if path is None:
        exp, where = Experiment(), "defaults"
    else:
        file = resolve_named("experiments", path)
        where = str(file)
        exp = build(Experiment, read_toml(file), where)
    overrides = overrides or {}
    if overrides:
        exp = _apply(exp, overrides, "command line")
    return resolve(
        exp,
        "command line" if "body" in overrides else where,
        "command line" if "world" in overrides else where,
    )
