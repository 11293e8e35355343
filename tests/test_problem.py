"""Your own optimiser: `stickles.Problem` on flat vectors and
`stickles.Recorder` storing its run as a strategy's run is stored."""

import csv
import math

import numpy as np
import pytest
from helpers import PROBLEM_FRAMES, draw, one_error, run_cli

import stickles
from stickles.config import Setup, load_experiment
from stickles.engines import evaluate
from stickles.errors import StickleError
from stickles.evolve import evolve
from stickles.replay.from_run import run_scenes
from stickles.results.store import open_store
from stickles.strategies.ga import random_genomes
from stickles.strategies.registry import EXTERNAL


def _one_line(e: pytest.ExceptionInfo, *needles: str) -> str:
    text = str(e.value)
    assert "\n" not in text, text
    for needle in needles:
        assert needle in text, text
    return text


# -- Problem ------------------------------------------------------------------


def test_problem_maps_flat_rows_onto_genomes_and_back(problem):
    n_dof = problem.body.n_dof
    assert problem.dim == n_dof * 2 * 2 == 72
    X = draw(problem, 5, 1)
    g = problem.genomes(X)
    assert g.shape == (5, n_dof, 2, 2)
    # row-major: joint, sine, then amplitude and phase
    assert g[2, 3, 1, 0] == X[2, (3 * 2 + 1) * 2 + 0]
    assert np.all((g[..., 1] >= 0) & (g[..., 1] < 1))  # phases wrapped
    back = problem.flat(g)
    assert np.array_equal(back[:, 0::2], X[:, 0::2])  # amplitudes as given
    assert np.allclose(np.mod(X[:, 1::2], 1.0), back[:, 1::2])
    assert np.array_equal(problem.flat(problem.genomes(back)), back)


def test_x0_and_sigma0_are_the_papers_generation_0(problem):
    n_dof = problem.body.n_dof
    expected = random_genomes(np.random.default_rng(7), 1, n_dof, 2, 0.15)
    assert np.array_equal(problem.x0(7), expected.reshape(problem.dim))
    g = problem.genomes(problem.x0(7)[None])
    assert np.abs(g[..., 0]).max() <= 0.15
    assert problem.sigma0 == pytest.approx(0.15 / math.sqrt(3))
    lower, upper = problem.bounds()
    assert lower.shape == upper.shape == (problem.dim,)
    assert np.array_equal(lower[0::2], -np.ones(36))
    assert np.array_equal(lower[1::2], np.zeros(36))
    assert np.array_equal(upper, np.ones(problem.dim))


def test_evaluate_is_metres_to_maximise_in_one_launch(problem, monkeypatch):
    X = draw(problem, 6, 2)
    want = evaluate(problem.genomes(X), problem.body, problem.world, "numpy").fitness
    engine = problem.engine
    calls = []
    real = engine.evaluate
    monkeypatch.setattr(engine, "evaluate", lambda job: calls.append(job) or real(job))
    got = problem.evaluate(X)
    assert got.shape == (6,) and got.dtype == np.float64
    assert np.array_equal(got, want)
    assert np.array_equal(problem.loss(X), -want)
    assert len(calls) == 2 and calls[0].batch == 6  # one launch a call
    assert problem.engine is engine  # kept warm between calls


@pytest.mark.parametrize(
    "X, needle",
    [
        (np.zeros(72), "got (72,)"),
        (np.zeros((3, 71)), "got (3, 71)"),
        (np.zeros((0, 72)), "got (0, 72)"),
        (np.zeros((2, 36, 2)), "got (2, 36, 2)"),
        (np.full((2, 72), np.nan), "row 0 holds NaN"),
        (np.vstack([np.zeros(72), np.full(72, np.inf)]), "row 1 holds NaN or inf"),
        (np.zeros((2, 72), dtype=complex), "dtype complex128"),
        (np.zeros((2, 72), dtype=bool), "dtype bool"),
        (np.array([["a"] * 72]), "dtype <U1"),
        ([[None] * 72], "dtype object"),
    ],
)
def test_bad_candidates_are_one_error_naming_the_shape(problem, X, needle):
    for call in (problem.evaluate, problem.loss, problem.genomes):
        with pytest.raises(StickleError) as e:
            call(X)
        _one_line(e, "(n, 72)", needle)


def test_problem_takes_the_command_lines_names_and_checks_them(tmp_path):
    with pytest.raises(StickleError) as e:
        stickles.Problem("no-such-body", engine="numpy")
    _one_line(e, "Problem", "body")
    with pytest.raises(StickleError) as e:
        stickles.Problem(ns=0, engine="numpy")
    _one_line(e, "Problem", "ns")
    p = stickles.Problem(world="torso-locked", ns=1, engine="numpy")
    assert p.world.name == "torso-locked" and p.dim == p.body.n_dof * 2
    assert p.setup.experiment.precision == "float64"


# -- Recorder -----------------------------------------------------------------


def _record(problem, path, generations=3, n=8, **kw):
    """A few generations of a random search; the best fitness seen."""
    best = -np.inf
    with stickles.Recorder(path, problem, optimiser="random", **kw) as rec:
        for g in range(generations):
            X = draw(problem, n, g)
            f = problem.evaluate(X)
            rec.generation(X, f)
            best = max(best, float(f.max()))
    return rec, best


def test_a_recorded_run_reads_as_ours(problem, tmp_path, capsys):
    run = tmp_path / "outside"
    settings = {"sigma0": problem.sigma0, "popsize": 8}
    rec, best = _record(problem, run, settings=settings)
    with open_store(run) as store:
        info = store.run()
        assert info.status == "done" and info.engine == "numpy"
        setup = Setup.from_json(info.config)
        exp = setup.experiment
        assert exp.strategy == EXTERNAL and exp.total_generations == 3
        assert exp.external.optimiser == "random"
        assert exp.external.settings == settings
        assert exp.external.population == 8
        assert setup.world.frames == PROBLEM_FRAMES
        gen, index, stored_best, genome = store.best(info.run_id)
        assert stored_best == best
        genomes, fitness = store.population(info.run_id, 1)
        assert np.array_equal(genomes, problem.genomes(draw(problem, 8, 1)))
        assert np.array_equal(fitness, problem.evaluate(draw(problem, 8, 1)))
        assert store.provenance(info.run_id)[0][0] == 0
        assert store.checkpoint(info.run_id) is None
    _, scenes, warnings = run_scenes(run, "best", top=1)
    assert warnings == [] and scenes[0].scores[0] == best  # the same metres

    code, out, err = run_cli(capsys, "show", run)
    assert code == 0, err
    assert "random (an outside optimiser): population 8" in out
    assert "3 of 3 generations" in out and f"best {best:.4f} m" in out
    # the commands as a user types them: each writes into the run's folder
    for command, written in (
        (("replay", run), "replay.html"),
        (("plot", run), "figure7.png"),
        (("export", run, "--table", "generations"), "generations.csv"),
    ):
        code, out, err = run_cli(capsys, *command)
        assert code == 0 and f"wrote {run / written}" in out, err
        assert (run / written).stat().st_size > 0
    csv_path = run / "generations.csv"
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    assert [int(r["gen"]) for r in rows] == [0, 1, 2]
    assert max(float(r["best"]) for r in rows) == best

    code, out, err = run_cli(capsys, "evolve", "--resume", run)
    one_error(code, err, "its strategy is 'external'", "random", "cannot continue")


def test_a_results_file_takes_an_outside_run_beside_ours(problem, tmp_path, small):
    db = tmp_path / "mixed.db"
    setup = load_experiment(small)
    evolve(setup, tmp_path / "ours")
    _record(problem, db, generations=2)
    rec, _ = _record(problem, db, generations=1, name="second")
    with open_store(db) as store:
        runs = store.runs()
        assert [r.name for r in runs] == ["mixed", "second"]
        assert runs[1].run_id == rec.run_id


@pytest.mark.parametrize("stop", [RuntimeError("optimiser failed"), KeyboardInterrupt])
def test_a_stopped_recording_keeps_its_generations(problem, tmp_path, stop):
    run = tmp_path / "cut"
    with pytest.raises(type(stop) if isinstance(stop, Exception) else stop):
        with stickles.Recorder(run, problem, optimiser="cut") as rec:
            for g in range(2):
                X = draw(problem, 4, g)
                rec.generation(X, problem.evaluate(X))
            raise stop
    with open_store(run) as store:
        info = store.run()
        assert info.status == "interrupted"
        assert [g.gen for g in store.generations(info.run_id)] == [0, 1]


def _hostile(problem, rec):
    X = draw(problem, 4, 9)
    f = problem.evaluate(X)
    bad_f = f.copy()
    bad_f[2] = np.nan
    return [
        ((X, bad_f), "fitness must be finite: entry 2 is nan"),
        ((X, np.append(f, 0.0)), "fitness must be 4 numbers, shape (4,)"),
        ((X[:3], f), "fitness must be 3 numbers"),
        ((X[:, :-1], f), "must have shape (n, 72)"),
        ((X, f.astype(complex)), "dtype complex128"),
        ((X, f[:, None]), "got shape (4, 1)"),
        ((np.where(X == X[1, 5], np.nan, X), f), "X must be finite: row 1"),
        ((X.astype(str), f), "dtype <U"),
        ((problem.genomes(X)[:, :-1], f), "genomes must have shape (n, 18, 2, 2)"),
    ]


def test_hostile_input_is_one_error_and_keeps_what_was_told(problem, tmp_path):
    run = tmp_path / "hostile"
    with stickles.Recorder(run, problem, optimiser="h") as rec:
        X = draw(problem, 4, 0)
        rec.generation(X, problem.evaluate(X))
        for args, needle in _hostile(problem, rec):
            with pytest.raises(StickleError) as e:
                rec.generation(*args)
            _one_line(e, "Recorder.generation", needle)
        X = draw(problem, 4, 1)
        rec.generation(X, problem.evaluate(X))
    with open_store(run) as store:
        info = store.run()
        assert info.status == "done"
        assert [g.gen for g in store.generations(info.run_id)] == [0, 1]


def test_an_uncaught_bad_generation_leaves_the_file_whole(problem, tmp_path):
    run = tmp_path / "uncaught"
    with pytest.raises(StickleError, match="fitness must be finite"):
        with stickles.Recorder(run, problem, optimiser="h") as rec:
            X = draw(problem, 4, 0)
            rec.generation(X, problem.evaluate(X))
            rec.generation(X, np.full(4, np.inf))
    with open_store(run) as store:
        info = store.run()
        assert info.status == "interrupted"
        assert len(store.generations(info.run_id)) == 1


def test_a_path_that_is_not_a_results_file_is_refused(problem, tmp_path):
    text = tmp_path / "notes.db"
    text.write_text("not a database\n" * 10)
    with pytest.raises(StickleError) as e:
        with stickles.Recorder(text, problem, optimiser="x"):
            pass
    _one_line(e, "notes.db", "not a stickles run database")
    assert text.read_text() == "not a database\n" * 10
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    with pytest.raises(StickleError) as e:
        stickles.Recorder(a_file, problem, optimiser="x")
    _one_line(e, "is a file, not a folder")
    full = tmp_path / "full"
    _record(problem, full, generations=1)
    with pytest.raises(StickleError) as e:
        stickles.Recorder(full, problem, optimiser="x")
    _one_line(e, "already exists and is not empty")
    with open_store(full) as store:
        assert len(store.runs()) == 1 and len(store.generations(store.run().run_id))


def test_recorder_checks_its_own_arguments(problem, tmp_path):
    with pytest.raises(StickleError) as e:
        stickles.Recorder(tmp_path / "a", problem, optimiser="x", settings={"f": len})
    _one_line(e, "settings must be JSON data")
    with pytest.raises(StickleError) as e:
        stickles.Recorder(tmp_path / "b", problem, optimiser=" ")
    _one_line(e, "optimiser", "must name the optimiser")
    rec = stickles.Recorder(tmp_path / "c", problem, optimiser="x")
    with pytest.raises(StickleError, match="in a `with`"):
        rec.generation(draw(problem, 2, 0), np.zeros(2))
    assert not (tmp_path / "c").exists()


def test_an_experiment_naming_external_is_not_run(tmp_path, small):
    setup = load_experiment(small, {"strategy": "external"})
    with pytest.raises(StickleError) as e:
        evolve(setup, tmp_path / "ext")
    _one_line(e, "its strategy is 'external'", "cannot continue")


def test_an_opencl_run_replays_to_the_metres_its_script_saw(tmp_path):
    try:
        problem = stickles.Problem(ns=2, frames=PROBLEM_FRAMES, engine="opencl")
    except StickleError as e:  # no OpenCL platform here
        pytest.skip(f"OpenCL engine unavailable: {e}")
    run = tmp_path / "cl"
    _, best = _record(problem, run, generations=2, n=16)
    with open_store(run) as store:
        assert store.best(store.run().run_id)[2] == best
    _, scenes, warnings = run_scenes(run, "best", top=1)
    assert warnings == [] and scenes[0].scores[0] == best
