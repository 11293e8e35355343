"""Where OpenCL is missing (no platform, or no importable pyopencl) the
package still works: `stickles evolve` refuses in one line naming the flag,
`--engine numpy` runs, `stickles --version` says what is there."""

import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pyopencl as cl
import pytest

import stickles
from stickles.cli import main
from stickles.results.store import open_store

ROOT = Path(__file__).parent.parent


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(list(args))
    out, err = capsys.readouterr()
    return info.value.code, out, err


@pytest.fixture
def no_platform(monkeypatch):
    def none():
        raise cl.LogicError("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")

    monkeypatch.setattr(cl, "get_platforms", none)


@pytest.fixture
def no_pyopencl(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyopencl", None)  # import fails


def one_error(err: str) -> str:
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    return err


def test_version_names_the_package_numpy_pyopencl_and_platforms(capsys):
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0
    want = [
        f"stickles {stickles.__version__}",
        f"numpy {np.__version__}",
        f"pyopencl {version('pyopencl')}",
    ] + [
        f"OpenCL platform: {p.name.strip()} ({p.version.strip()})"
        for p in cl.get_platforms()
    ]
    assert out.splitlines() == want


def test_the_changelog_has_this_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert f"\n## [{stickles.__version__}] - " in text


def test_without_a_platform_evolve_refuses_naming_the_flag(
    no_platform, small, tmp_path, capsys
):
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--config",
        str(small),
        "--engine",
        "opencl",
        "--out",
        str(out),
    )
    assert code == 2 and "no OpenCL platform found" in one_error(err)
    assert "--engine numpy" in err and not out.exists()
    code, _, err = run_cli(capsys, "devices")
    assert code == 2 and "--engine numpy" in one_error(err)
    code, shown, _ = run_cli(capsys, "--version")
    assert code == 0 and shown.splitlines()[3] == (
        "OpenCL platform: none found (the numpy engine needs none: --engine numpy)"
    )


@pytest.mark.parametrize("missing", ["no_platform", "no_pyopencl"])
def test_without_opencl_the_numpy_engine_runs(
    missing, request, small, tmp_path, capsys
):
    request.getfixturevalue(missing)
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys, "evolve", "--config", str(small), "--engine", "numpy", "--out", str(out)
    )
    assert code == 0, err
    with open_store(out) as s:
        run = s.run()
        assert len(s.generations(run.run_id)) == 3
        [(_, info)] = s.provenance(run.run_id)
    assert info["engine"] == "numpy" and info["numpy"] == np.__version__


def test_without_pyopencl_evolve_refuses_naming_the_flag(
    no_pyopencl, small, tmp_path, capsys
):
    out = tmp_path / "run"
    code, _, err = run_cli(
        capsys,
        "evolve",
        "--config",
        str(small),
        "--engine",
        "opencl",
        "--out",
        str(out),
    )
    assert code == 2 and "pyopencl is not importable" in one_error(err)
    assert "--engine numpy" in err and not out.exists()
    code, shown, _ = run_cli(capsys, "--version")
    assert code == 0 and shown.splitlines()[3].startswith(
        "OpenCL platform: pyopencl is not importable"
    )
