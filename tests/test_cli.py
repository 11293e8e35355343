"""The command line: evolve, resume, record, show, and one-line errors."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import one_error, run_cli

from stickles import evolve as driver
from stickles.body import load_body
from stickles.config import load_experiment
from stickles.engines import evaluate
from stickles.evolve import Run, engine_for
from stickles.results.store import Store, open_store


@pytest.mark.parametrize(
    "text, args, needles",
    [
        ("nope = 1\n", [], ["unknown key 'nope'"]),
        ("seed = 'x'\n", [], ["key 'seed'", "integer"]),
        ("[ga]\ntop_k = 70\n", [], ["key 'top_k'", "initial_population"]),
        ("[controller]\nns = 0\n", [], ["key 'ns'", ">= 1"]),
        ("body = 'blob'\n", [], ["key 'body'", "unknown body 'blob'"]),
        ("", ["--ns", "0"], ["command line", "key 'ns'"]),
        ("", ["--body", "blob"], ["command line", "unknown body 'blob'"]),
        ("", ["--set", "engine=cuda"], ["command line", "key 'engine'"]),
        ("", ["--set", "precision=half"], ["key 'precision'"]),
        ("", ["--engine", "cuda"], ["'--engine'", "'cuda' is not one of 'opencl'"]),
        ("", ["--precision", "half"], ["'--precision'", "'float32', 'float64'"]),
        ("", ["--set", "ga.mutaton=0.1"], ["command line", "unknown key 'ga.mutaton'"]),
        ("", ["--set", "ga.mutation=big"], ["command line", "key 'mutation'"]),
        ("", ["--set", "cma_es.sigma0"], ["--set takes KEY=VALUE"]),
    ],
)
def test_bad_configs_stop_with_one_red_line_and_status_2(
    tmp_path, capsys, text, args, needles
):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, err = run_cli(
        capsys, "evolve", "--config", str(path), "--out", str(tmp_path / "run"), *args
    )
    one_error(code, err, *needles)
    assert not (tmp_path / "run").exists()  # stopped before any work


def test_the_installed_command_prints_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[ga]\ntop_k = 70\n")
    proc = subprocess.run(
        [sys.executable, "-m", "stickles", "evolve", "--config", str(path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    one_error(proc.returncode, proc.stderr, "key 'top_k'")
    assert proc.stdout == ""


def test_missing_run_folders_are_one_line_errors(tmp_path, capsys):
    missing = str(tmp_path / "runs" / "none")
    for args in (
        ["show", missing],
        ["evolve", "--resume", missing],
        [
            "record",
            missing,
            "--generation",
            "0",
            "--index",
            "0",
            "--out",
            str(tmp_path / "x.npz"),
        ],
    ):
        code, _, err = run_cli(capsys, *args)
        one_error(code, err, "no such run folder")


def test_evolve_show_record_end_to_end(tmp_path, capsys, small):
    out = tmp_path / "runs" / "small"
    code, text, _ = run_cli(capsys, "evolve", "--config", str(small), "--out", str(out))
    assert code in (0, None)
    assert "gen 2  best" in text and "time over 3 generations: eval" in text
    assert (out / "best-by-generation.png").is_file()

    code, text, _ = run_cli(capsys, "show", str(out))
    assert code in (0, None)
    assert "status done" in text and "(3 of 3 generations)" in text
    assert "median" in text

    with open_store(out) as store:
        info = store.run()
        genomes, fitness = store.population(info.run_id, 1)
    npz = tmp_path / "traj.npz"
    code, text, _ = run_cli(
        capsys,
        "record",
        str(out),
        "--generation",
        "1",
        "--index",
        "4",
        "--out",
        str(npz),
    )
    assert code in (0, None) and "16 frames" in text
    body = load_body("stickle")
    with np.load(npz) as d:
        assert d["vertices"].shape == (16, body.n_vertices, 3)
        assert d["contacts"].shape == (16, body.n_vertices)
        assert d["joint_angles"].shape == (16, body.n_dof)
        assert d["com"].shape == (16, 3)
        assert d["fitness"] == d["stored_fitness"] == fitness[4]
        assert (d["genome"] == genomes[4]).all()
        assert np.isclose(
            d["com"][-1, 0] - d["com"][0, 0], d["fitness"], rtol=0, atol=1e-12
        )
        assert abs(d["vertices"][..., 2].min(axis=1)).max() < 1e-9
        lo, hi = np.radians(d["dof_limits"][:, 0]), np.radians(d["dof_limits"][:, 2])
        assert (
            (d["joint_angles"] >= lo - 1e-12) & (d["joint_angles"] <= hi + 1e-12)
        ).all()
        assert [tuple(p) for p in d["bones"]] == body.segments()
        assert len(d["bone_names"]) == len(d["bones"])
        assert list(d["dof_names"]) == [x.name for x in body.dofs]
        assert json.loads(str(d["world"]))["duration"] == 0.25
        assert json.loads(str(d["body"]))["name"] == "stickle"
        assert json.loads(str(d["run"]))["engine"] == "numpy"


def test_record_refuses_a_bad_index_or_generation(tmp_path, capsys, small):
    out = tmp_path / "run"
    run_cli(capsys, "evolve", "--config", str(small), "--out", str(out))
    npz = str(tmp_path / "t.npz")
    code, _, err = run_cli(
        capsys, "record", str(out), "--generation", "0", "--index", "12", "--out", npz
    )
    one_error(code, err, "stickles 0..11")
    code, _, err = run_cli(
        capsys, "record", str(out), "--generation", "9", "--index", "0", "--out", npz
    )
    one_error(code, err, "--generation '9'", "0..2")


def test_record_hands_its_device_to_the_runs_engine(tmp_path, capsys, small):
    """`record --device` reaches the engine: the numpy run's engine refuses
    it, as `evolve --engine numpy --device` does, and writes nothing."""
    out = tmp_path / "run"
    run_cli(capsys, "evolve", "--config", str(small), "--out", str(out))
    npz = tmp_path / "t.npz"
    args = ("record", str(out), "--generation", "0", "--index", "0")
    code, _, err = run_cli(capsys, *args, "--out", str(npz), "--device", "0:0")
    one_error(code, err, "engine 'numpy' takes no device option")
    assert not npz.exists()


def test_an_existing_run_folder_needs_resume(tmp_path, capsys, small):
    out = str(tmp_path / "run")
    run_cli(capsys, "evolve", "--config", str(small), "--out", out)
    code, _, err = run_cli(capsys, "evolve", "--config", str(small), "--out", out)
    one_error(code, err, "already exists", "--resume")
    code, _, err = run_cli(capsys, "evolve", "--resume", out, "--seed", "3")
    one_error(code, err, "give no other option")


def test_ctrl_c_then_resume_from_the_command_line(tmp_path, capsys, small, monkeypatch):
    real = driver.get_engine
    calls = []

    def interrupting(*args, **options):
        engine = real(*args, **options)
        evaluate = engine.evaluate

        def flaky(job):
            calls.append(1)
            if len(calls) == 2:
                raise KeyboardInterrupt
            return evaluate(job)

        engine.evaluate = flaky
        return engine

    cut, whole = str(tmp_path / "cut"), str(tmp_path / "whole")
    monkeypatch.setattr(driver, "get_engine", interrupting)
    code, text, _ = run_cli(capsys, "evolve", "--config", str(small), "--out", cut)
    assert code == 130 and f"stickles evolve --resume {cut}" in text
    monkeypatch.setattr(driver, "get_engine", real)
    run_cli(capsys, "evolve", "--resume", cut)
    run_cli(capsys, "evolve", "--config", str(small), "--out", whole)
    with open_store(cut) as a, open_store(whole) as b:
        ra, rb = a.run(), b.run()
        assert ra.status == rb.status == "done"
        for ga, gb in zip(
            a.generations(ra.run_id), b.generations(rb.run_id), strict=True
        ):
            assert (ga.best, ga.mean, ga.median, ga.worst) == (
                gb.best,
                gb.mean,
                gb.median,
                gb.worst,
            )
            pa = a.population(ra.run_id, ga.gen)
            pb = b.population(rb.run_id, gb.gen)
            assert all(x.tobytes() == y.tobytes() for x, y in zip(pa, pb, strict=True))


def test_the_default_engine_is_opencl_as_the_readme_says(
    tmp_path, capsys, small, monkeypatch
):
    real, asked = driver.get_engine, []

    def spy(name, precision=None, device=None):
        asked.append(name)
        return real("numpy", precision)

    monkeypatch.setattr(driver, "get_engine", spy)
    small.write_text(small.read_text().replace("engine = 'numpy'\n", ""))
    run_cli(
        capsys,
        "evolve",
        "--config",
        str(small),
        "--out",
        str(tmp_path / "run"),
        "--generations",
        "1",
    )
    assert asked == ["opencl"]  # README: `--engine opencl` (the default)


def test_show_and_record_read_a_file_holding_many_runs(tmp_path, capsys):
    db = tmp_path / "sweep.db"
    with Store(db) as store:
        for seed in (1, 2):
            setup = load_experiment(
                None,
                {
                    "engine": "numpy",
                    "generations": 2,
                    "seed": seed,
                    "ga.initial_population": 6,
                    "ga.top_k": 2,
                },
            )
            setup = dataclasses.replace(setup, world=setup.world.with_frames(5))
            run = Run.create(
                store,
                engine_for(setup)[0],
                f"seed{seed}",
                run_id=f"r{seed}",
                sweep_id="sw",
            )
            while not run.done:
                g = run.ask()
                run.tell(evaluate(g, setup.body, setup.world, "numpy"), 0.0)
    code, text, _ = run_cli(capsys, "show", str(db))
    assert code in (0, None) and "2 runs" in text
    assert "seed1" in text and "seed2" in text and "sw" in text
    code, text, _ = run_cli(capsys, "show", str(db), "--run-id", "r2")
    assert code in (0, None) and "seed2" in text and "(2 of 2 generations)" in text
    npz = tmp_path / "r2.npz"
    code, _, err = run_cli(
        capsys,
        "record",
        str(db),
        "--generation",
        "1",
        "--index",
        "0",
        "--out",
        str(npz),
    )
    one_error(code, err, "holds 2 runs")
    run_cli(
        capsys,
        "record",
        str(db),
        "--generation",
        "1",
        "--index",
        "0",
        "--out",
        str(npz),
        "--run-id",
        "r2",
    )
    with np.load(npz) as d:
        assert json.loads(str(d["run"]))["run_id"] == "r2"
        assert d["fitness"] == d["stored_fitness"]


def test_verify_command_passes_and_refuses_bad_arguments(capsys):
    code, out, _ = run_cli(
        capsys,
        "verify",
        "--n",
        "4",
        "--frames",
        "20",
        "--ns",
        "2",
        "--body",
        "stickle",
        "--world",
        "torso-locked",
    )
    assert code == 0 and "PASS: 4/4 stickles bit-identical" in out
    code, _, err = run_cli(capsys, "verify", "--n", "0")
    one_error(code, err, "--n must be at least 1, got 0")
    code, _, err = run_cli(capsys, "verify", "--precision", "float16", "--n", "2")
    one_error(
        code, err, "'--precision'", "'float16' is not one of 'float32', 'float64'"
    )
    code, _, err = run_cli(capsys, "verify", "--n", "2", "--body", "no-such-body")
    one_error(code, err, "unknown body 'no-such-body'")


def test_device_option_errors_are_one_line(capsys, tmp_path):
    code, _, err = run_cli(
        capsys, "evolve", "--device", "no-such-device", "--out", str(tmp_path / "r")
    )
    one_error(code, err, "no OpenCL device matches 'no-such-device'")
    assert not (tmp_path / "r").exists()
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--engine",
        "numpy",
        "--device",
        "0:0",
        "--out",
        str(tmp_path / "r"),
    )
    one_error(code, err, "engine 'numpy' takes no device option")
