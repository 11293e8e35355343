"""How `stickles bench` finds its CPU peers: the `stickles.peers` entry-point
group of the peers' own package (bench/peers/pyproject.toml), never a path;
which are available and why the others are not; and that without the peers
(the wheel alone) it still benches opencl and numpy."""

import sys
import tomllib
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from stickles import benchmark
from stickles.benchmark import engines
from stickles.benchmark.engines import FAST, PEER_GROUP, PEERS
from stickles.errors import StickleError

PYPROJECT = Path(__file__).resolve().parents[1] / "bench" / "peers" / "pyproject.toml"


@pytest.fixture
def declared(monkeypatch):
    """Replace the installed entry points of PEER_GROUP with the given ones."""

    def use(*points: EntryPoint) -> None:
        monkeypatch.setattr(engines, "entry_points", lambda group: points)
        engines.installed_peers.cache_clear()

    yield use
    engines.installed_peers.cache_clear()


def test_the_peers_package_declares_every_peer_the_bench_knows_with_its_builds():
    table = tomllib.loads(PYPROJECT.read_text())
    points = table["project"]["entry-points"][PEER_GROUP]
    assert set(points) == set(PEERS)
    # the package's Peer objects, loaded as the bench loads them
    for kind, value in points.items():
        peer = EntryPoint(kind, value, PEER_GROUP).load()
        assert (peer.exact is not None) == ("" in PEERS[kind])
        assert (peer.fast is not None) == (FAST in PEERS[kind])
        assert peer.needs in table["project"]["optional-dependencies"]


def test_without_the_peers_package_the_bench_says_how_to_install_it(declared):
    declared()
    status = engines.peer_status()
    assert list(status) == list(PEERS)
    for why in status.values():
        assert why == (
            "peers package not installed: pip install './bench/peers[all]' "
            "in a source checkout"
        )
    with pytest.raises(StickleError, match="the numba peer cannot run here: peers "):
        benchmark.run_bench(batches=(4,), frames=3, engines=["numba"], repeat=1)


def test_a_peer_whose_library_is_missing_is_named_with_it(declared):
    declared(
        EntryPoint("numba", "stickles_peers:NUMBA", PEER_GROUP),
        EntryPoint("jax", "test_peers_found:NO_LIBRARY", PEER_GROUP),
        EntryPoint("numba-vec", "no_such_package_here:PEER", PEER_GROUP),
    )
    status = engines.peer_status()
    assert status["numba"] == "available"
    assert status["jax"] == (
        "no_such_library_here not installed: pip install "
        "'./bench/peers[no_such_library_here]' in a source checkout"
    )
    assert status["taichi"].startswith("not declared by the installed peers package")
    assert status["numba-vec"].startswith(
        "its entry point no_such_package_here:PEER does not load: No module named"
    )
    lines = engines.peer_lines()
    assert lines[0] == "peers available: numba"
    assert f"peer missing: jax ({status['jax']})" in lines


class _NoLibrary:
    needs = "no_such_library_here"


NO_LIBRARY = _NoLibrary()


def test_the_default_bench_without_peers_benches_opencl_and_numpy(declared, capsys):
    declared()
    report = benchmark.main(batches=(4,), frames=3, repeat=1, quiet=True)
    assert report["settings"]["engines"] == ["opencl-f32", "opencl-f64", "numpy"]
    assert report["missing"]["numba"].startswith("the numba peer cannot run here")
    assert set(report["peers"]) == set(PEERS)
    printed = " ".join(capsys.readouterr().out.split())
    assert "peers available: none" in printed
    assert "peer missing: taichi (peers package not installed: pip install " in printed


def test_a_build_a_peer_does_not_have_is_an_error():
    with pytest.raises(StickleError, match="only its full-speed build: taichi-fast"):
        engines.peer_engine("taichi", "float64", fast=False)


def test_the_peers_are_found_without_touching_sys_path():
    before = list(sys.path)
    status = engines.peer_status()
    assert sys.path == before
    assert all(why == "available" or "install" in why for why in status.values())
