"""A sweep's cell run by an outside optimiser (stickles.sweep.outside):
pycma's CMA-ES (examples/pycma_cell.py) against the paper's GA at one
budget, killed and resumed, and compared by a claim."""

import csv
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import one_error, quiet, run_cli

from stickles.config import Setup
from stickles.errors import StickleError
from stickles.results.store import open_store
from stickles.strategies.budget import evaluations
from stickles.sweep.driver import run_sweep
from stickles.sweep.outside import OUTSIDE
from stickles.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
CELL = ROOT / "examples" / "pycma_cell.py"
CLAIMS = ROOT / "examples" / "pycma_vs_ga_claims.toml"

# the GA's 12 + 2 x 18 = 48 stickles are 3 generations of 16 for CMA-ES
SWEEP = """
name = "vs"
seeds = 2
frames = 20
[base]
engine = "numpy"
evaluations = 48
[base.ga]
initial_population = 12
top_k = 3
[base.external]
optimiser = "pycma"
population = 16
entry = "{entry}"
[axes]
strategy = ["paper", "external"]
"""


def _sweep(folder: Path, entry: str = f"{CELL}:run") -> Path:
    path = folder / "vs.toml"
    path.write_text(SWEEP.format(entry=entry))
    return path


def _generations(db: Path) -> dict[str, list[tuple]]:
    """Every run's generations (their scores and best index), by run id."""
    with open_store(db) as s:
        return {
            r.run_id: [
                (g.gen, g.best, g.mean, g.median, g.worst, g.best_index)
                for g in s.generations(r.run_id)
            ]
            for r in s.runs()
        }


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """The sweep run once, never stopped."""
    folder = tmp_path_factory.mktemp("whole")
    db = folder / "vs.db"
    out = run_sweep(load_sweep(_sweep(folder)), db, console=quiet())
    assert (out.total, out.written) == (4, 4)
    return db


def test_an_outside_cell_runs_beside_the_ga_at_equal_evaluations(whole, capsys):
    with open_store(whole) as s:
        runs = s.runs()
        assert {r.status for r in runs} == {"done"}
        spent = {}
        for r in runs:
            exp = Setup.from_json(r.config).experiment
            spent[exp.strategy, r.seed] = evaluations(exp, len(s.generations(r.run_id)))
            if exp.strategy == "external":  # as a sweep keeps ours: no populations
                with pytest.raises(StickleError, match="not kept|only"):
                    s.population(r.run_id, 2)
                assert s.checkpoint(r.run_id) is None
                assert s.best(r.run_id)[3].shape == (18, 3, 2)
        assert {int(e[-1]) for e in spent.values()} == {48}
        assert len(spent[("external", 0)]) == 3 and len(spent[("paper", 0)]) == 3
        shards = dict(s.db.execute("SELECT run_id, shard_id FROM sweep_runs"))
    kinds = {Setup.from_json(r.config).experiment.strategy: r.run_id for r in runs}
    assert shards[kinds["external"]] == OUTSIDE != shards[kinds["paper"]]

    out = whole.parent / "runs.csv"
    code, _, err = run_cli(capsys, "export", whole, "--table", "runs", "--out", out)
    assert code == 0, err
    with open(out) as f:
        made_by = {(r["strategy"], r["optimiser"]) for r in csv.DictReader(f)}
    assert made_by == {("paper", "paper"), ("external", "pycma")}


def test_the_claims_compare_the_outside_cell_with_the_ga(whole, capsys):
    code, out, err = run_cli(capsys, "sweep", "report", whole, "--claims", CLAIMS)
    assert code == 0, err
    verdicts = ("reproduced", "refuted", "inconclusive")
    line = next(s for s in out.splitlines() if "cma-ends-better:" in s)
    assert line.split()[0] in verdicts, line
    with open(whole.parent / "vs-report" / "claims.csv") as f:
        [row] = [r for r in csv.DictReader(f) if r["block"] == "all"]
    assert row["verdict"] in verdicts and (row["a_n"], row["b_n"]) == ("2", "2")
    with open(whole.parent / "vs-report" / "runs.csv") as f:
        assert {r["optimiser"] for r in csv.DictReader(f)} == {"paper", "pycma"}


KILLER = """
import os, signal, sys
from stickles.sweep.driver import run_sweep
from stickles.sweep.spec import load_sweep

def kill(run_id, gen, stats):
    if run_id == sys.argv[3] and gen == 1:
        os.kill(os.getpid(), signal.SIGKILL)

run_sweep(load_sweep(sys.argv[1]), sys.argv[2], console=None, on_generation=kill)
"""


def test_a_killed_outside_run_starts_again_to_the_same_generations(whole, tmp_path):
    sweep = load_sweep(_sweep(tmp_path))
    last = [p for p in sweep.runs if p.setup.experiment.strategy == "external"][-1]
    db = tmp_path / "killed.db"
    proc = subprocess.run(
        [sys.executable, "-c", KILLER, str(tmp_path / "vs.toml"), db, last.run_id],
        capture_output=True,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()[-2000:]
    with open_store(db) as s:
        status = {r.run_id: r.status for r in s.runs()}
        assert status.pop(last.run_id) == "running"
        assert len(s.generations(last.run_id)) == 2
        assert set(status.values()) == {"done"} and len(status) == 3
    out = run_sweep(sweep, db, console=quiet())
    assert (out.skipped, out.written) == (3, 1)
    assert _generations(db) == _generations(whole)


SHORT = """
def run(problem, recorder):
    X = problem.x0(recorder.seed) + 0.1 * __import__("numpy").ones(
        (recorder.population, problem.dim))
    recorder.generation(X, problem.evaluate(X))
"""


def test_an_outside_cell_that_falls_short_is_one_error(tmp_path, capsys):
    (tmp_path / "short.py").write_text(SHORT)
    sweep = _sweep(tmp_path, f"{tmp_path / 'short.py'}:run")
    db = tmp_path / "short.db"
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    one_error(code, err, "strategy=external/s0", "pycma told 1 of its 3 generations")
    with open_store(db) as s:
        status = {r.name: r.status for r in s.runs()}
    assert status["vs/strategy=external/s0"] == "interrupted"
    assert np.array([v == "done" for v in status.values()]).sum() == 2


@pytest.mark.parametrize(
    ("entry", "needle"),
    [
        ("nowhere.py:run", "no file nowhere.py"),
        ("no_such_module_here:run", "cannot import it"),
        (f"{CELL}:walk", "has no function 'walk'"),
        ("run", 'must be "module:function"'),
    ],
)
def test_a_bad_entry_is_one_error_before_any_work(tmp_path, capsys, entry, needle):
    sweep = _sweep(tmp_path, entry)
    db = tmp_path / "bad.db"
    code, _, err = run_cli(capsys, "sweep", "run", sweep, "--db", db)
    one_error(code, err, needle)
    assert not db.exists()


def test_the_dry_run_counts_the_outside_runs_apart(tmp_path, capsys):
    sweep = _sweep(tmp_path)
    code, out, err = run_cli(
        capsys, "sweep", "run", sweep, "--db", tmp_path / "d.db", "--dry-run"
    )
    assert code == 0, err
    assert "4 runs (0 done, 4 to run) in 1 shard and 2 outside runs" in out
    code, _, err = run_cli(
        capsys, "sweep", "run", _sweep(tmp_path, "x.py:run"), "--dry-run"
    )
    one_error(code, err, "no file x.py")
