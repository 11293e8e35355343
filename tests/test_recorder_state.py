"""An outside optimiser's state handed to `stickles.Recorder` as data, kept in
the run's checkpoint, and the run continued from its own script
(`Recorder(..., resume=True)`)."""

import base64
import csv
import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import cma
import numpy as np
import pytest
from helpers import PROBLEM_FRAMES, draw, one_error, run_cli

import stickles
from stickles.config import load_experiment
from stickles.errors import StickleError
from stickles.evolve import evolve
from stickles.replay.from_run import run_scenes
from stickles.results.plain import ARRAY, MAX_DEPTH, from_plain, to_plain
from stickles.results.store import open_store

HOST = Path(stickles.__file__).resolve().parents[1]


def _same(a, b) -> bool:
    """Equal as stored data: arrays of one dtype, shape and bits; dicts,
    lists and scalars of one type and value."""
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
        )
    if isinstance(a, dict):
        return (
            type(b) is dict and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
        )
    if isinstance(a, list):
        return type(b) is list and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float):  # -0.0 and 0.0 differ
        return type(b) is float and a.hex() == b.hex()
    return type(a) is type(b) and a == b


def _rich_state() -> dict:
    rng = np.random.default_rng(4)
    arrays = {
        name: np.array(values, dtype=name)
        for name, values in (
            ("bool", [True, False]),
            ("int8", [-128, 127]),
            ("uint8", [0, 255]),
            ("int16", [-(2**15), 2**15 - 1]),
            ("uint32", [0, 2**32 - 1]),
            ("int64", [-(2**63), 2**63 - 1]),
            ("uint64", [0, 2**64 - 1]),
            ("float16", [65504.0, -6e-8]),
        )
    }
    return {
        "mean": rng.standard_normal(72),
        "C": rng.standard_normal((3, 4, 5)).astype(np.float32),
        "tiny": np.array([5e-324, -0.0, 1.7976931348623157e308]),
        "scalar": np.array(2.5),
        "empty": np.zeros((0, 3)),
        "arrays": arrays,
        "nested": {"a": [1, [2.0, {"b": None}], "x"], "big": 2**80, "t": True},
        "sigma": 0.0866,
        "zero": -0.0,
        "generator": dict(np.random.default_rng(7).bit_generator.state),
    }


def test_plain_data_round_trips_exactly():
    state = _rich_state()
    back = from_plain(json.loads(json.dumps(to_plain(state))), "state")
    assert _same(state, back)
    assert to_plain((1, (2, 3))) == [1, [2, 3]]  # a tuple comes back a list
    rng = np.random.default_rng(7)
    rng.standard_normal(3)
    again = np.random.default_rng(0)
    stored = json.loads(json.dumps(to_plain(rng.bit_generator.state)))
    again.bit_generator.state = from_plain(stored, "state")
    assert np.array_equal(again.random(5), rng.random(5))  # the same draws on
    big_endian = np.arange(-3, 3, dtype=">i4").reshape(2, 3)
    back = from_plain(to_plain(big_endian), "state")
    assert back.dtype == np.int32 and np.array_equal(back, big_endian)
    got = to_plain({"f": np.float32(0.1), "i": np.int16(-3), "b": np.bool_(True)})
    assert got == {"f": float(np.float32(0.1)), "i": -3, "b": True}
    assert type(got["i"]) is int and type(got["b"]) is bool


def _self_holding() -> dict:
    d: dict = {}
    d["me"] = d
    return d


@pytest.mark.parametrize(
    "state, needle",
    [
        ({"es": object()}, "state['es'] is of type object"),
        ({"sigma": float("nan")}, "state['sigma'] is nan: JSON cannot carry NaN"),
        ({"x": [1.0, float("inf")]}, "state['x'][1] is inf"),
        ({"C": np.array([[1.0, np.nan]])}, "state['C'] is an array holding NaN"),
        ({"z": np.zeros(2, dtype=complex)}, "is an array of complex128"),
        ({"s": np.array(["a"])}, "is an array of <U1"),
        ({"o": np.array([None])}, "is an array of object"),
        ({1: 2.0}, "state has the key 1, not a string"),
        ({ARRAY: "float64"}, f"has the key {ARRAY!r}, which marks an array"),
        ({"set": {1, 2}}, "state['set'] is of type set"),
        ({"b": b"raw"}, "state['b'] is of type bytes"),
        ({"c": 1j}, "state['c'] is of type complex"),
        (_self_holding(), f"nested more than {MAX_DEPTH} deep (or holds itself)"),
    ],
)
def test_a_state_that_is_not_data_is_refused(state, needle):
    with pytest.raises(StickleError) as e:
        to_plain(state)
    text = str(e.value)
    assert "\n" not in text and needle in text, text
    assert "a state holds only None, bools, ints" in text


def _b64(a) -> str:
    return base64.b64encode(np.asarray(a).tobytes()).decode()


@pytest.mark.parametrize(
    "data",
    [
        {ARRAY: "float64", "shape": [3], "b64": _b64([1.0, 2.0])},
        {ARRAY: "object", "shape": [1], "b64": _b64([1])},
        {ARRAY: "float64", "shape": [1], "b64": "not base64!"},
        {ARRAY: "bool", "shape": [1], "b64": _b64(np.uint8([2]))},
        {ARRAY: "float64", "shape": [1], "b64": _b64([np.nan])},
        {ARRAY: "float64", "shape": [1], "values": [1.0]},
        {ARRAY: "float64", "shape": [-1], "b64": ""},
        {ARRAY: "float64", "shape": [1], "b64": _b64([1.0]), "code": "x"},
        {"x": float("nan")},
    ],
)
def test_damaged_stored_data_is_one_error(data):
    with pytest.raises(StickleError) as e:
        from_plain(data, "run r: its stored state")
    assert "\n" not in str(e.value) and "its stored state" in str(e.value)


def _record(problem, run, gens, n=6, **kw):
    """`gens` generations of a random search, each told with a state; the
    recorder and the last state handed."""
    state = None
    with stickles.Recorder(run, problem, optimiser="walk", **kw) as rec:
        for g in range(gens):
            X = draw(problem, n, g)
            state = {"g": g, "mean": X.mean(axis=0), "rows": X.astype(np.float32)}
            rec.generation(X, problem.evaluate(X), state=state)
    return rec, state


def test_the_state_is_stored_and_given_back_on_resume(problem, tmp_path):
    run = tmp_path / "walk"
    rec, state = _record(problem, run, 2)
    assert _same(rec.state, state)
    again = stickles.Recorder(run, problem, optimiser="walk", resume=True)
    assert again.generations == 2 and _same(again.state, state)
    assert again.run_id == rec.run_id and again.seed == 0
    with again:
        rich = _rich_state()
        X = draw(problem, 6, 2)
        again.generation(X, problem.evaluate(X), state=rich)
    assert _same(stickles.Recorder(run, problem, "walk", resume=True).state, rich)
    with stickles.Recorder(run, problem, optimiser="walk", resume=True) as more:
        X = draw(problem, 6, 3)
        more.generation(X, problem.evaluate(X))  # no state: none is kept
    after = stickles.Recorder(run, problem, optimiser="walk", resume=True)
    assert after.generations == 4 and after.state is None
    with open_store(run) as store:
        info = store.run()
        assert info.status == "done"
        assert [g.gen for g in store.generations(info.run_id)] == [0, 1, 2, 3]
        assert [g for g, _ in store.provenance(info.run_id)] == [0, 2, 3]
        assert store.checkpoint(info.run_id) is None


def test_a_bad_state_stores_nothing_and_keeps_the_last(problem, tmp_path):
    run = tmp_path / "bad"
    with stickles.Recorder(run, problem, optimiser="walk") as rec:
        X = draw(problem, 4, 0)
        rec.generation(X, problem.evaluate(X), state={"m": X.mean(axis=0)})
        kept = rec.state
        for bad in ({"es": cma}, {"m": np.full(3, np.nan)}, [1, {2: 3}]):
            with pytest.raises(StickleError) as e:
                rec.generation(draw(problem, 4, 1), np.zeros(4), state=bad)
            assert "\n" not in str(e.value)
            assert str(e.value).startswith("Recorder.generation: state")
        assert rec.generations == 1 and _same(rec.state, kept)
    back = stickles.Recorder(run, problem, optimiser="walk", resume=True)
    assert back.generations == 1 and _same(back.state, kept)


def test_resume_refuses_another_problem_or_optimiser(problem, tmp_path, small):
    run = tmp_path / "walk"
    _record(problem, run, 2, settings={"step": 0.1}, seed=5)
    refusals = [
        (dict(optimiser="pycma"), "optimiser 'walk', not 'pycma'"),
        (
            dict(problem=stickles.Problem(ns=3, frames=PROBLEM_FRAMES, engine="numpy")),
            "NS 2 (dim 72), not this problem's NS 3 (dim 108)",
        ),
        (
            dict(problem=stickles.Problem(ns=2, frames=40, engine="numpy")),
            "world 'rotating' (30 frames), not this problem's world 'rotating' (40",
        ),
        (
            dict(
                problem=stickles.Problem(
                    world="torso-locked", ns=2, frames=PROBLEM_FRAMES, engine="numpy"
                )
            ),
            "world 'rotating' (30 frames), not this problem's world 'torso-locked'",
        ),
        (dict(settings={"step": 0.2}), "settings {'step': 0.1}, not {'step': 0.2}"),
        (dict(seed=6), "seed 5, not 6"),
        (dict(generations=1), "2 generations already, more than 1"),
    ]
    for change, needle in refusals:
        kw = {"problem": problem, "optimiser": "walk", **change}
        with pytest.raises(StickleError) as e:
            stickles.Recorder(run, resume=True, **kw)
        text = str(e.value)
        assert "\n" not in text and "cannot resume it" in text and needle in text
    ok = stickles.Recorder(run, problem, "walk", {"step": 0.1}, 9, 5, resume=True)
    assert ok.planned == 9 and ok.settings == {"step": 0.1} and ok.seed == 5

    ours = tmp_path / "ours"
    evolve(load_experiment(small), ours)
    with pytest.raises(StickleError) as e:
        stickles.Recorder(ours, problem, optimiser="walk", resume=True)
    assert "not an outside optimiser's" in str(e.value)
    assert f"stickles evolve --resume {ours}" in str(e.value)
    with pytest.raises(StickleError, match="no such run folder"):
        stickles.Recorder(tmp_path / "none", problem, "walk", resume=True)
    db = tmp_path / "two.db"
    _record(problem, db, 1)
    _record(problem, db, 1, name="second")
    with pytest.raises(StickleError, match="holds 2 runs .*name one with name="):
        stickles.Recorder(db, problem, "walk", resume=True)
    second = stickles.Recorder(db, problem, "walk", name="second", resume=True)
    assert second.name == "second" and second.generations == 1


def test_a_damaged_stored_state_is_one_error(problem, tmp_path):
    run = tmp_path / "walk"
    _record(problem, run, 1)
    with sqlite3.connect(run / "run.db") as db:
        db.execute(
            "UPDATE checkpoints SET strategy_state = ?",
            (
                json.dumps(
                    {
                        "strategy": "external",
                        "format": 1,
                        "state": {ARRAY: "float64", "shape": [2], "b64": _b64([1.0])},
                    }
                ),
            ),
        )
    db.close()
    with pytest.raises(StickleError) as e:
        stickles.Recorder(run, problem, "walk", resume=True)
    assert "\n" not in str(e.value) and "its stored state is a damaged array" in str(
        e.value
    )


KILLED = """
import os
import numpy as np
import stickles

problem = stickles.Problem("stickle", "rotating", ns=2, frames={frames},
                           engine="numpy")
with stickles.Recorder("{run}", problem, optimiser="walk") as rec:
    for g in range(5):
        X = problem.x0(g) + 0.05 * np.random.default_rng(g).standard_normal((6, 72))
        rec.generation(X, problem.evaluate(X), state={{"g": g, "x": X[0]}})
        if g == 2:
            os._exit(9)  # killed: no exit of the `with`, no status set
"""


def test_a_killed_script_resumed_is_a_run_show_and_export_read(
    problem, tmp_path, capsys
):
    run = tmp_path / "killed"
    script = tmp_path / "script.py"
    script.write_text(KILLED.format(frames=PROBLEM_FRAMES, run=run))
    done = subprocess.run(
        [sys.executable, str(script)],
        env={**os.environ, "PYTHONPATH": str(HOST)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 9, done.stderr
    with open_store(run) as store:
        assert store.run().status == "running"  # as a kill leaves it
    code, out, err = run_cli(capsys, "evolve", "--resume", run)
    one_error(
        code,
        err,
        "cannot continue",
        f"stickles.Recorder('{run}', problem,",
        "optimiser='walk', resume=True)",
    )
    seen = []
    with stickles.Recorder(run, problem, optimiser="walk", resume=True) as rec:
        assert rec.generations == 3 and rec.state["g"] == 2
        first = rec.state["x"]
        assert first.shape == (72,) and first.dtype == np.float64
        for g in range(rec.generations, 5):
            X = problem.x0(g) + 0.05 * np.random.default_rng(g).standard_normal((6, 72))
            f = problem.evaluate(X)
            rec.generation(X, f, state={"g": g})
            seen.append(float(f.max()))
    code, out, err = run_cli(capsys, "show", run)
    assert code == 0, err
    assert "5 of 5 generations" in out
    code, out, err = run_cli(capsys, "export", run, "--table", "generations")
    assert code == 0, err
    with open(run / "generations.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["gen"]) for r in rows] == [0, 1, 2, 3, 4]
    assert [float(r["best"]) for r in rows[3:]] == seen
    with open_store(run) as store:
        info = store.run()
        assert info.status == "done"
        assert [g for g, _ in store.provenance(info.run_id)] == [0, 3]
        best = store.best(info.run_id)[2]
    _, scenes, warnings = run_scenes(run, "best", top=1)
    assert warnings == [] and scenes[0].scores[0] == best  # re-simulated


def _cma_state(es) -> dict:
    return {"mean": es.mean, "sigma": es.sigma, "C": es.sm.C}


def _cma_generation(es, problem, rec) -> None:
    X = np.array(es.ask())
    loss = problem.loss(X)
    es.tell(list(X), list(loss))
    rec.generation(X, -loss, state=_cma_state(es))


def test_pycma_goes_on_from_its_stored_mean_sigma_and_covariance(problem, tmp_path):
    run = tmp_path / "cma"
    options = {"popsize": 6, "seed": 1, "verbose": -9}
    es = cma.CMAEvolutionStrategy(problem.x0(0), problem.sigma0, options)
    with stickles.Recorder(run, problem, optimiser="pycma") as rec:
        for _ in range(3):
            _cma_generation(es, problem, rec)
    with stickles.Recorder(run, problem, optimiser="pycma", resume=True) as rec:
        s = rec.state
        assert s["mean"].tobytes() == es.mean.tobytes() and s["sigma"] == es.sigma
        assert s["C"].tobytes() == es.sm.C.tobytes()
        options["seed"] = 1 + rec.generations
        again = cma.CMAEvolutionStrategy(s["mean"], s["sigma"], options)
        again.sm.C = s["C"]
        again.sm.update_now(-1)
        B, D = again.sm.B, again.sm.D  # what it samples with: this C
        assert np.allclose((B * D**2) @ B.T, es.sm.C, rtol=0, atol=1e-12)
        assert np.array_equal(again.mean, es.mean) and again.sigma == es.sigma
        for _ in range(rec.generations, 5):
            _cma_generation(again, problem, rec)
    with open_store(run) as store:
        assert len(store.generations(store.run().run_id)) == 5
