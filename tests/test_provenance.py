"""Provenance: every new run and sweep run records what produced it (versions,
device, CPU, kernel builds), `stickles show` prints it, old files read as
before."""

import hashlib
import json
import platform
import shutil
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from helpers import quiet

import stickles
from stickles.cli import main
from stickles.config import load_experiment
from stickles.engines import Job, opencl
from stickles.engines.layout import pack
from stickles.errors import StickleError
from stickles.evolve import evolve, resume
from stickles.results.schema import SCHEMA_VERSION
from stickles.results.store import open_store

OLD = Path(__file__).parent / "data" / "pre-speed-limit"


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    out, err = capsys.readouterr()
    return info.value.code, out, err


def sessions(folder: Path) -> list[tuple[int, dict]]:
    with open_store(folder) as s:
        return s.provenance(s.run().run_id)


def test_a_numpy_run_records_the_software_and_the_machine(small, tmp_path, capsys):
    out = tmp_path / "run"
    code, _, err = run_cli(capsys, "evolve", "--config", str(small), "--out", str(out))
    assert code == 0, err
    [(start, info)] = sessions(out)
    assert start == 0
    assert info["stickles"] == stickles.__version__
    assert info["numpy"] == np.__version__
    assert info["python"] == platform.python_version()
    assert info["pyopencl"] == version("pyopencl")
    assert (info["engine"], info["precision"], info["device"]) == (
        "numpy",
        "float64",
        "numpy",
    )
    assert "build_options" not in info  # numpy builds no kernel
    code, shown, _ = run_cli(capsys, "show", str(out))
    assert code == 0
    assert f"software: stickles {stickles.__version__}, Python " in shown
    assert f"numpy {np.__version__}" in shown and f"machine: {info['cpu']}" in shown


def test_an_opencl_run_records_its_device_and_kernel_build(small, tmp_path, capsys):
    setup = load_experiment(small, {"engine": "opencl", "generations": 2})
    out = evolve(setup, tmp_path / "run", quiet())
    [(_, info)] = sessions(out)
    device = opencl.select_device(None)
    assert info["device"] == device.name.strip()
    assert info["platform"] == device.platform.name.strip()
    assert info["platform_version"] == device.platform.version.strip()
    genomes = np.zeros((1, setup.body.n_dof, setup.experiment.controller.ns, 2))
    packed = pack([Job(genomes, setup.body, setup.world)], "float32", info["vw"])
    want = opencl.build_options(
        "float32",
        packed.vw,
        packed.max_v,
        packed.max_bones,
        packed.max_dof,
        packed.topology,
        False,
        packed.ns,
    )
    assert info["build_options"] == [" ".join(want)]
    code, shown, _ = run_cli(capsys, "show", str(out))
    assert code == 0
    assert f"device: {device.name.strip()} ({device.platform.name.strip()}" in shown
    line = next(x for x in shown.splitlines() if x.startswith("kernel build: "))
    assert "-DREAL=float " in line and "-DVW=" in line
    assert "-DHULL_EPS" not in line and "constants of the numerical recipe" in line


def test_a_resumed_run_records_each_session(small, tmp_path, capsys):
    setup = load_experiment(small, {})

    def stop_after_gen_1(run_id, gen, stats):
        if gen == 1:
            raise KeyboardInterrupt

    folder = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        evolve(setup, folder, quiet(), on_generation=stop_after_gen_1)
    assert [start for start, _ in sessions(folder)] == [0]
    resume(folder, quiet())
    assert [start for start, _ in sessions(folder)] == [0, 2]
    code, shown, _ = run_cli(capsys, "show", str(folder))
    assert code == 0
    assert "generations 0-1:" in shown and "generations 2-2:" in shown


def test_old_files_read_as_before_and_say_so(tmp_path, capsys):
    for name in ("numpy.db", "opencl.db"):
        path = tmp_path / name
        shutil.copy(OLD / name, path)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        code, shown, _ = run_cli(capsys, "show", str(path))
        assert code == 0 and "(2 of 5 generations)" in shown
        assert "provenance: not recorded" in shown
        assert hashlib.sha256(path.read_bytes()).hexdigest() == digest
        with open_store(path, write=True) as s:  # a writer upgrades it
            assert s.db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
            assert s.provenance(s.run().run_id) == []


def test_provenance_that_is_not_a_json_object_is_one_error(small, tmp_path, capsys):
    out = tmp_path / "run"
    evolve(load_experiment(small, {}), out, quiet())
    with open_store(out, write=True) as s:
        s.db.execute("UPDATE provenance SET info = '[1, 2'")
    code, _, err = run_cli(capsys, "show", str(out))
    assert code == 2
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert "provenance from generation 0 is not valid JSON" in err
    with open_store(out, write=True) as s:
        s.db.execute("UPDATE provenance SET info = ?", (json.dumps([1]),))
    with open_store(out) as s, pytest.raises(StickleError, match="not a JSON obj"):
        s.provenance(s.run().run_id)
