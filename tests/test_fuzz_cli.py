"""A search for crashes: body, world, experiment and sweep files generated from
their schemas and broken in random ways, and command lines built from the
commands' options with good and bad values, run through `stickles.cli.main`.

Every example must end with status 0 or 2 (130 never: nothing interrupts),
never with an exception; on status 2 stderr is one `error: ` line; and no
file that existed before (run folders, results files, inputs) changes, and
no reader leaves a journal, WAL or lock file beside a store.
"""

import contextlib
import hashlib
import io
import itertools
import math
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

from stickles.cli import main

# bounded for CI; STICKLES_FUZZ_EXAMPLES=2000 searches longer, and pytest's
# --hypothesis-show-statistics counts the exit statuses by command
EXAMPLES = int(os.environ.get("STICKLES_FUZZ_EXAMPLES", "100"))
BROKEN_NUMBERS = [
    -1,
    0,
    -0.0,
    1e-300,
    1e300,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    10**18,
    -(10**18),
    2**63,
]
BROKEN_OTHERS = ["text", "", True, [1, 2], {"a": 1}]
SECONDS = ["inf", "nan", "-inf", "1e999", "0.001"]  # --every, as typed
COUNTER = itertools.count()


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"


def toml_text(table: dict) -> str:
    """A table of scalars, sub-tables and arrays of tables as TOML."""
    lines, subs = [], []
    for key, value in table.items():
        if isinstance(value, dict) and key in ("ga", "controller", "base", "axes"):
            subs.append((key, value))
        elif (
            isinstance(value, list)
            and value
            and all(isinstance(v, dict) for v in value)
            and key == "bone"
        ):
            subs.append((key, value))
        else:
            lines.append(f'"{key}" = {toml_value(value)}')
    for key, value in subs:
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f'"{k}" = {toml_value(v)}' for k, v in value.items()]
        else:
            for bone in value:
                dofs = bone.get("dof")
                tables = isinstance(dofs, list) and all(
                    isinstance(d, dict) for d in dofs
                )
                lines.append("[[bone]]")
                lines += [
                    f'"{k}" = {toml_value(v)}'
                    for k, v in bone.items()
                    if k != "dof" or not tables
                ]
                for dof in dofs if tables else []:
                    lines.append("[[bone.dof]]")
                    lines += [f'"{k}" = {toml_value(v)}' for k, v in dof.items()]
    return "\n".join(lines) + "\n"


def good_world(draw) -> dict:
    fps = draw(st.sampled_from([10, 30, 60]))
    return {
        "fps": fps,
        "duration": draw(st.integers(1, 6)) / fps,
        "cushion": draw(st.sampled_from([0.01, 0.02, 0.5])),
        "period": draw(st.sampled_from([0.5, 1.0])),
        "gravity": draw(st.sampled_from([1.62, 9.81])),
        "rotation": draw(st.booleans()),
    }


def good_body(draw) -> dict:
    dof = {
        "name": "hip",
        "axis": draw(st.sampled_from("xyz")),
        "lo": -30,
        "neutral": 0,
        "hi": draw(st.sampled_from([0, 30, 180])),
        "group": "left_leg",
    }
    knee = {
        "name": "knee",
        "axis": "y",
        "lo": 0,
        "neutral": 10,
        "hi": 90,
        "group": "right_leg",
    }
    return {
        "name": "fuzz",
        "bone": [
            {"name": "torso", "length": 0.6, "mass": 30.0, "direction": [0, 0, 1]},
            {
                "name": "leg",
                "parent": "torso",
                "attach": "start",
                "offset": [0, 0.1, 0],
                "length": draw(st.sampled_from([0.3, 0.9])),
                "mass": 5.0,
                "direction": [0, 0, -1],
                "dof": [dof],
            },
            {
                "name": "shin",
                "parent": "leg",
                "length": 0.4,
                "mass": 3.0,
                "direction": [0, 0, -1],
                "dof": [knee],
            },
        ],
    }


def good_experiment(draw, body: str, world: str) -> dict:
    top_k = draw(st.integers(1, 2))
    return {
        "body": body,
        "world": world,
        "engine": "numpy",
        "seed": draw(st.integers(0, 2**63 - 1)),
        "generations": draw(st.integers(1, 2)),
        "controller": {"ns": draw(st.integers(1, 3))},
        "ga": {
            "initial_population": draw(st.integers(top_k, 5)),
            "top_k": top_k,
            "mutation": draw(st.sampled_from([0.0, 0.15, 2.0])),
            "diversity": 0.15,
            "elite": draw(st.integers(0, top_k)),
        },
    }


def break_table(draw, table: dict) -> dict:
    """Replace, remove or add a key somewhere in `table` (nested tables and
    lists of tables included)."""
    paths = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                paths.append(path + [k])
                walk(v, path + [k])
        elif isinstance(node, list) and all(isinstance(v, dict) for v in node):
            for i, v in enumerate(node):
                walk(v, path + [i])

    walk(table, [])
    path = draw(st.sampled_from(paths))
    parent = table
    for step in path[:-1]:
        parent = parent[step]
    action = draw(st.sampled_from(["value", "value", "value", "remove", "add"]))
    if action == "remove":
        del parent[path[-1]]
    elif action == "add":
        parent["bogus_key"] = 1
    else:
        parent[path[-1]] = draw(st.sampled_from(BROKEN_NUMBERS + BROKEN_OTHERS))
    return table


def write(draw, folder: Path, name: str, table: dict) -> Path:
    """The table as a file, or as a broken file: other bytes, cut short, not
    UTF-8, empty, a folder or missing."""
    path = folder / f"{name}.toml"
    text = toml_text(table)
    damage = draw(
        st.sampled_from(
            ["none"] * 30 + ["cut", "latin1", "empty", "folder", "missing", "garbage"]
        )
    )
    if damage == "folder":
        path.mkdir()
    elif damage != "missing":
        data = {
            "none": text.encode(),
            "cut": text[: len(text) // 2].encode(),
            "latin1": (text + "# \xe9\n").encode("latin-1"),
            "empty": b"",
            "garbage": b"\xff\xfe\x00[[[\n",
        }[damage]
        path.write_bytes(data)
    return path


@st.composite
def files(draw, folder: Path) -> dict[str, Path]:
    """A world, a body, an experiment naming them and a sweep of it, each
    broken with some probability."""
    world, body = good_world(draw), good_body(draw)
    if draw(st.integers(0, 3)) == 0:
        world = break_table(draw, world)
    if draw(st.integers(0, 5)) == 0:
        body = break_table(draw, body)
    w = write(draw, folder, "world", world)
    b = write(draw, folder, "body", body)
    exp = good_experiment(draw, str(b), str(w))
    if draw(st.integers(0, 3)) == 0:
        exp = break_table(draw, exp)
    e = write(draw, folder, "exp", exp)
    axes = draw(
        st.sampled_from(
            [
                {"controller.ns": [1, 2]},
                {"world": [str(w), "torso-locked"]},
                {"ga.mutation": [0.1, 0.2]},
                {"body": [str(b)]},
                {},
            ]
        )
    )
    sweep = {
        "base": str(e),
        "seeds": draw(st.sampled_from([1, 2, [0, 5]])),
        "generations": 1,
        "frames": draw(st.integers(1, 5)),
        "axes": axes,
    }
    if draw(st.integers(0, 3)) == 0:
        sweep = break_table(draw, sweep)
    s = write(draw, folder, "sweep", sweep)
    return {"world": w, "body": b, "exp": e, "sweep": s}


def paths(
    area: dict, folder: Path, suffix: str, stores: bool = True
) -> st.SearchStrategy:
    """Where a command may be told to write: fresh names, and every kind of
    bad place (half and half); the user's results files unless not `stores`
    (`sweep run` rightly adds to those)."""
    fresh = st.sampled_from([folder / f"new{suffix}", folder / "sub" / f"new{suffix}"])
    mine = [area["run"] / "run.db", area["db"]] if stores else []
    return fresh | st.sampled_from(
        [
            *mine,
            area["notes"],
            area["fake_png"],
            area["notes"] / f"x{suffix}",
            Path("/proc/stickles") / f"x{suffix}",
            area["run"],
            folder / "new.txt",
            area["run"] / f"out{suffix}",
        ]
    )


@st.composite
def command(draw, area: dict) -> list[str]:
    folder = area["tmp"] / f"ex{next(COUNTER)}"
    folder.mkdir()
    made = draw(files(folder))
    run, db = area["run"], area["db"]
    store = st.sampled_from(
        [run, db, run / "run.db", area["notes"], folder / "no", area["empty"]]
    )
    number = st.sampled_from(["0", "1"]) | st.sampled_from(
        ["-1", "7", "99999999999999999999", "x"]
    )
    name = draw(
        st.sampled_from(
            [
                "evolve",
                "resume",
                "show",
                "record",
                "replay",
                "plot",
                "sweep run",
                "sweep status",
                "sweep report",
                "export",
            ]
        )
    )
    if name == "evolve":
        args = [
            "evolve",
            "--config",
            made["exp"],
            "--out",
            draw(paths(area, folder, "")),
        ]
        for option, values in (
            ("--ns", number),
            ("--generations", number),
            ("--body", st.just(made["body"])),
            ("--world", st.just(made["world"])),
            ("--seed", number),
        ):
            if draw(st.integers(0, 3)) == 0:
                args += [option, draw(values)]
        args += ["--engine", "numpy"]
    elif name == "resume":
        args = ["evolve", "--resume", draw(store)]
        if draw(st.booleans()):
            args += ["--run-id", draw(st.sampled_from(["", "0", "zz", "a"]))]
    elif name == "show":
        args = ["show", draw(store)]
    elif name == "record":
        args = [
            "record",
            draw(store),
            "--generation",
            draw(number),
            "--index",
            draw(number),
            "--out",
            draw(paths(area, folder, ".npz")),
        ]
    elif name == "replay":
        args = ["replay", draw(store), "--top", draw(st.sampled_from(["1", "0"]))]
        if draw(st.booleans()):
            args += ["--out", draw(paths(area, folder, ".html"))]
        if draw(st.booleans()):
            args += ["--gif", draw(paths(area, folder, ".gif"))]
        args += [
            "--generation",
            draw(st.sampled_from(["last", "best", "0,1", "9", "x"])),
        ]
    elif name == "plot":
        args = ["plot", draw(store), "--out", draw(paths(area, folder, ".png"))]
    elif name == "sweep run":
        db = draw(paths(area, folder, ".db", stores=False))
        args = ["sweep", "run", made["sweep"], "--db", db]
        if draw(st.booleans()):
            args += ["--shard-runs", draw(number)]
        if draw(st.booleans()):  # malformed only: a real one is waited for
            args += ["--scheduler", draw(st.sampled_from(["", "x y", "tcp://h:0"]))]
        if draw(st.booleans()):
            args.append("--dry-run")
    elif name == "sweep status":
        args = ["sweep", "status", draw(store)]
        if draw(st.booleans()):
            args += ["--watch", "--every", draw(number | st.sampled_from(SECONDS))]
    elif name == "export":
        args = [
            "export",
            draw(store),
            "--table",
            draw(st.sampled_from(["runs", "generations", "cells", "x"])),
            "--out",
            draw(paths(area, folder, draw(st.sampled_from([".csv", ".parquet"])))),
        ]
    else:
        args = ["sweep", "report", draw(store), "--out", draw(paths(area, folder, ""))]
    if name in ("record", "replay", "plot", "sweep report", "export") and draw(
        st.booleans()
    ):
        args.append("--force")
    return [str(a) for a in args]


def snapshot(root: Path) -> dict[str, str]:
    return {
        str(p): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def area(tmp_path_factory):
    """The user's files: a finished run, a sweep's results file, notes, a
    text file named like a PNG, an empty file; `tmp` for each example."""
    root = tmp_path_factory.mktemp("fuzz")
    keep = root / "keep"
    keep.mkdir()
    world = keep / "w.toml"
    world.write_text("fps = 30\nduration = 0.1\n")
    exp = keep / "e.toml"
    exp.write_text(
        f"world = '{world}'\nengine = 'numpy'\ngenerations = 2\n"
        "[ga]\ninitial_population = 4\ntop_k = 2\n"
    )
    sweep = keep / "s.toml"
    sweep.write_text(f"base = '{exp}'\nseeds = 2\n[axes]\n'controller.ns' = [1, 2]\n")
    for args in (
        ["evolve", "--config", str(exp), "--out", str(keep / "run")],
        ["sweep", "run", str(sweep), "--db", str(keep / "sweep.db")],
    ):
        with pytest.raises(SystemExit), contextlib.redirect_stdout(io.StringIO()):
            main(args)
    (keep / "notes.txt").write_text("my notes\n")
    (keep / "fake.png").write_text("not an image\n")
    (keep / "empty.db").touch()
    tmp = root / "tmp"
    tmp.mkdir()
    return {
        "keep": keep,
        "run": keep / "run",
        "db": keep / "sweep.db",
        "before": snapshot(keep),
        "notes": keep / "notes.txt",
        "fake_png": keep / "fake.png",
        "empty": keep / "empty.db",
        "tmp": tmp,
    }


# no shrinking: the examples share the user's files, so the first failure is
# the one to see, as it was drawn
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_no_input_crashes_it_or_changes_what_exists(area, data):
    args = data.draw(command(area))
    before = dict(area["before"])  # the user's files (not earlier examples')
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(args)
        except SystemExit as e:
            code = e.code
        else:
            code = 0
    text = err.getvalue()
    event(f"{' '.join(args[:2]) if args[0] == 'sweep' else args[0]}: status {code}")
    assert code in (0, 2), (args, code, text)
    if code == 2:
        lines = text.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (args, text)
    after = snapshot(area["keep"])
    fake = str(area["fake_png"])
    if "--force" in args:  # a text file named .png may be replaced then
        before.pop(fake, None)
        if fake in after:
            area["before"][fake] = after[fake]
    changed = {p for p in before if before[p] != after.get(p)}
    assert not changed, (args, changed)
    leftovers = [p for p in after if p.endswith(("-wal", "-shm", "-journal", ".lock"))]
    assert not leftovers, (args, leftovers)
