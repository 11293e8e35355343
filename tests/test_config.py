"""Experiment configs: defaults, the shipped file, validation, overrides."""

import dataclasses
import json
import math

import pytest

from stickles.config import (
    Controller,
    Experiment,
    Setup,
    load_experiment,
    with_overrides,
)
from stickles.errors import StickleError
from stickles.ranges import MAX_INT, Range, problems
from stickles.resources import configs_dir
from stickles.strategies.options import GA
from stickles.tomlio import Keyed, build


def write(tmp_path, text: str):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


def fails(tmp_path, text: str, *needles: str) -> str:
    path = write(tmp_path, text)
    with pytest.raises(StickleError) as info:
        load_experiment(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for needle in needles:
        assert needle in message
    return message


def test_defaults_are_the_papers_numbers():
    exp = Experiment()
    assert (exp.body, exp.world, exp.generations) == ("stickle", "rotating", 30)
    assert exp.engine == "opencl" and exp.precision is None
    assert exp.controller == Controller(ns=3)
    assert exp.ga == GA(
        initial_population=64, top_k=4, mutation=0.15, diversity=0.15, elite=0
    )
    assert exp.ga.children == 32


def test_paper_toml_is_the_default_experiment():
    setup = load_experiment("paper")
    assert setup.experiment == Experiment()
    assert setup.body.name == "stickle" and setup.body.n_dof == 18
    assert setup.world.name == "rotating" and setup.world.frames == 900


def test_every_shipped_experiment_loads():
    files = sorted((configs_dir() / "experiments").glob("*.toml"))
    assert files
    for path in files:
        load_experiment(path)


@pytest.mark.parametrize(
    "text, needles",
    [
        ("sead = 1\n", ["unknown key 'sead'"]),
        ("[ga]\ntop = 3\n", ["[ga]", "unknown key 'top'"]),
        ("seed = 'one'\n", ["key 'seed'", "must be an integer"]),
        ("[ga]\nmutation = 'a lot'\n", ["key 'mutation'", "must be a number"]),
        ("[ga]\ntop_k = 65\n", ["key 'top_k'", "initial_population (64)"]),
        ("[ga]\ninitial_population = 3\n", ["key 'top_k'", "got 4"]),
        ("[ga]\ntop_k = 0\n", ["key 'top_k'", ">= 1"]),
        ("[ga]\nelite = 5\n", ["key 'elite'", "top_k (4)"]),
        ("[ga]\ndiversity = -0.1\n", ["key 'diversity'", ">= 0"]),
        ("[controller]\nns = 0\n", ["[controller]", "key 'ns'", ">= 1"]),
        ("generations = 0\n", ["key 'generations'", ">= 1"]),
        ("seed = -1\n", ["key 'seed'", "0 .. 2**63 - 1"]),
        ("engine = 'cuda'\n", ["key 'engine'", "opencl, numpy"]),
        ("precision = 'float16'\n", ["key 'precision'", "'float32'"]),
        ("body = 'stikle'\n", ["key 'body'", "unknown body 'stikle'", "stickle"]),
        ("world = 'flat'\n", ["key 'world'", "unknown world 'flat'", "rotating"]),
        ("body = 'missing.toml'\n", ["key 'body'", "missing.toml: no such file"]),
        ("seed = \n", ["not valid TOML"]),
    ],
)
def test_a_bad_file_fails_with_one_line_naming_file_and_key(tmp_path, text, needles):
    fails(tmp_path, text, *needles)


def test_a_bad_body_file_named_by_path_fails_before_any_work(tmp_path):
    body = tmp_path / "bad-body.toml"
    body.write_text(
        "[[bone]]\nname = 'torso'\nlength = 0\nmass = 1\ndirection = [0, 0, 1]\n"
    )
    fails(
        tmp_path,
        f"body = '{body}'\n",
        "key 'body'",
        "bone 'torso'",
        "key 'length'",
        ">= 0.001",
    )


def test_overrides_replace_dotted_keys():
    exp = with_overrides(
        Experiment(),
        {
            "controller.ns": 4,
            "world": "torso-locked",
            "ga.top_k": 2,
            "precision": "float32",
        },
    )
    assert exp.controller.ns == 4 and exp.world == "torso-locked"
    assert exp.ga.top_k == 2 and exp.precision == "float32"
    assert exp.ga.initial_population == 64


@pytest.mark.parametrize(
    "overrides, needles",
    [
        ({"controller.nss": 4}, ["unknown key 'controller.nss'", "controller.ns"]),
        ({"ga": 3}, ["unknown key 'ga'"]),
        ({"controller.ns": 0}, ["key 'ns'", ">= 1"]),
        ({"ga.top_k": 100}, ["key 'top_k'"]),
        ({"seed": 1.5}, ["key 'seed'", "integer"]),
        ({"body": "nobody"}, ["key 'body'", "unknown body 'nobody'"]),
    ],
)
def test_a_bad_override_fails_naming_the_key(overrides, needles):
    with pytest.raises(StickleError) as info:
        with_overrides(Experiment(), overrides)
    message = str(info.value)
    assert message.startswith("command line: ")
    for needle in needles:
        assert needle in message


def test_file_then_overrides(tmp_path):
    path = write(tmp_path, "seed = 7\n[ga]\ntop_k = 2\n")
    setup = load_experiment(path, {"controller.ns": 2, "world": "torso-locked"})
    exp = setup.experiment
    assert (exp.seed, exp.ga.top_k, exp.controller.ns) == (7, 2, 2)
    assert setup.world.rotation is False
    with pytest.raises(StickleError, match="^command line: key 'world'"):
        load_experiment(path, {"world": "nowhere"})


def test_setup_round_trips_through_json_without_the_files():
    setup = load_experiment("paper", {"body": "asym-leg", "precision": "float64"})
    setup = dataclasses.replace(setup, world=setup.world.with_frames(30))
    again = Setup.from_json(setup.to_json())
    assert again.experiment == setup.experiment
    assert again.body == setup.body
    assert again.world == setup.world
    assert json.loads(again.to_json()) == json.loads(setup.to_json())


def test_a_toml_file_is_read_anew_when_it_changes_and_each_read_is_a_copy(tmp_path):
    from stickles.tomlio import read_toml

    path = tmp_path / "t.toml"
    path.write_text("a = 1\n[b]\nc = [1, 2]\n")
    first = read_toml(path)
    first["b"]["c"].append(3)
    assert read_toml(path) == {"a": 1, "b": {"c": [1, 2]}}
    path.write_text("a = 22\n")
    assert read_toml(path) == {"a": 22}
    path.write_text("a = [\n")
    with pytest.raises(StickleError, match="not valid TOML"):
        read_toml(path)


@dataclasses.dataclass(frozen=True)
class _Table:
    """A table with a required key, a vector and a list, for tomlio.build."""

    name: str
    at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tags: tuple[str, ...] = ()

    def check(self) -> list[tuple[str, str]]:
        return problems(self, {"at": Range(-1.0, 1.0, "m")})


@pytest.mark.parametrize(
    "table, where, message",
    [
        ({}, "f", "f: key 'name' missing"),
        ({"name": "a", "at": [0, 1]}, "f", "f: key 'at' must be a list of 3 numbers"),
        ({"name": "a", "at": [0, 0, 2]}, "f", "f: key 'at' must be >= -1 and <= 1 m"),
        ({"name": "a", "tags": [1]}, "f", "f: key 'tags' must be a list of strings"),
        ({"name": "a", "x": 1}, "f", "f: unknown key 'x' (known: at, name, tags)"),
        (
            {},
            Keyed("f: bone 'b'", table=" in a bone"),
            "f: bone 'b': key 'name': missing in a bone",
        ),
        (
            {"name": "a", "x": 1},
            Keyed("f", table=" here"),
            "f: key 'x': unknown key here (known:",
        ),
        (
            {"name": "a", "at": [0, 0, 2]},
            Keyed("f", "t 'a': "),
            "f: key \"t 'a': at\": must be >= -1",
        ),
    ],
)
def test_build_refuses_missing_keys_bad_vectors_and_lists_naming_the_key(
    table, where, message
):
    with pytest.raises(StickleError) as e:
        build(_Table, table, where)
    assert str(e.value).startswith(message)


def test_build_gives_vectors_and_lists_as_tuples_of_their_type():
    got = build(_Table, {"name": "a", "at": [0, 1, 0], "tags": ["x"]}, "f")
    assert got == _Table("a", (0.0, 1.0, 0.0), ("x",))
    assert all(isinstance(v, float) for v in got.at)


@pytest.mark.parametrize(
    "allowed, value, problem",
    [
        (Range(1, 1000, span=True), 0, "must be in 1 .. 1000, got 0"),
        (Range(0, MAX_INT, span=True), -1, "must be in 0 .. 2**63 - 1, got -1"),
        (Range(2), 1, "must be at least 2, got 1"),
        (Range(2, even=True), 3, "must be even and at least 2, got 3"),
        (Range(0.0, open_lo=True), 0.0, "must be a finite number > 0, got 0.0"),
        (Range(0.0, open_lo=True), math.inf, "must be a finite number > 0, got inf"),
        (Range(0, 1, open_lo=True, open_hi=True, span=True), 1, "must be in (0, 1)"),
        (Range(1e-3, 100.0, "m"), math.nan, "must be a finite number, got nan"),
        (Range(0, 1, open_lo=True), 0, "must be > 0 and <= 1, got 0"),
    ],
)
def test_a_range_words_its_bounds_as_the_messages_do(allowed, value, problem):
    assert allowed.problem(value).startswith(problem)
    assert allowed.problem(4 if math.isinf(allowed.hi) else allowed.hi / 2) is None
