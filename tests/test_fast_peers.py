"""The full-speed peers (`numba-fast`, `numba-vec-fast`, `jax-fast`,
`taichi-fast`) against the numpy reference: fast math changes bits, so they
agree to a stated tolerance, not exactly; and `--engines all` in the bench.

The tolerance, over 48 paper stickles x 120 frames of the rotating world: in
float64 every fitness within 1e-12 m of the reference's (FMAs and reordered
sums change the last bits; nothing is decided the other way); in float32 the
median within 1e-4 m and every one within 0.1 m (a rounding difference can
decide a fall the other way a frame earlier or later). Measured for Taichi:
float64 at most 3e-15 m; float32 median 2e-7 m, at most 1.6e-3 m."""

import numpy as np
import pytest
from helpers import peer

from stickles import benchmark
from stickles.benchmark.engines import engine_names
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.world import load_world

TOLERANCE = {"float64": (1e-12, 1e-12), "float32": (1e-4, 0.1)}  # median, max


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("kind", ["numba", "numba-vec", "jax", "taichi"])
def test_fast_peer_agrees_with_the_reference_to_its_tolerance(kind, precision):
    body, world = load_body("stickle"), load_world("rotating")
    engine = peer(kind, precision, fast=True)
    job = Job(benchmark.paper_genomes(48, body, 3, 7), body, world.with_frames(120))
    ref = ReferenceEngine(precision).evaluate(job).fitness
    got = engine.evaluate(job).fitness
    assert got.dtype == np.float64 and got.shape == ref.shape
    diff = np.abs(got - ref)
    median, most = TOLERANCE[precision]
    assert np.median(diff) <= median and diff.max() <= most
    assert np.abs(ref).max() > 0.1  # the stickles moved: the check has teeth
    assert (got != ref).any()  # fast math is on (FMAs): not the exact build
    tiny = np.array([5e-324])  # the peer left this process's arithmetic as
    assert (tiny * 1.0)[0] == 5e-324  # it was: no flush-to-zero of subnormals


def test_all_names_every_engine_exact_and_fast_in_both_precisions():
    names, everything = engine_names(["all"])
    assert everything and len(names) == len(set(names))
    for kind in ("numba", "numba-vec", "jax"):
        assert {kind, f"{kind}-f32", f"{kind}-fast", f"{kind}-f32-fast"} <= set(names)
    assert {"taichi-fast", "taichi-f32-fast"} <= set(names) and "taichi" not in names
    assert {"opencl-f32", "opencl-f64", "numpy", "numpy-f32"} <= set(names)
    assert engine_names(["numpy", "numba"]) == (["numpy", "numba"], False)


def test_bench_all_lists_what_this_machine_lacks_and_why(monkeypatch, capsys):
    monkeypatch.setattr(
        benchmark.runner, "engine_names", lambda _: (["numpy", "tpu-f16"], True)
    )
    report = benchmark.main(
        batches=(4,), frames=3, engines=["all"], repeat=1, quiet=True
    )
    assert [r["engine"] for r in report["results"]] == ["numpy"]
    assert report["settings"]["engines"] == ["numpy"]
    assert report["missing"]["tpu-f16"].startswith("unknown bench engine 'tpu-f16'")
    printed = " ".join(capsys.readouterr().out.split())
    assert "not on this machine: tpu-f16 (unknown bench engine 'tpu-f16'" in printed


def test_a_named_engine_the_machine_lacks_is_an_error():
    with pytest.raises(StickleError, match="only the opencl engines and the peers"):
        benchmark.run_bench(batches=(4,), frames=3, engines=["numpy-fast"], repeat=1)


def test_the_fastest_peer_may_be_a_full_speed_one_and_is_named():
    from stickles.benchmark.runner import _ratios

    rows = [
        {"engine": e, "batch": 64, "msfps": {"median": v}}
        for e, v in (
            ("opencl-f32", 30.0),
            ("opencl-f32-fast", 60.0),
            ("numba-f32", 2.0),
            ("numba-f32-fast", 3.0),
            ("jax-fast", 1.0),
        )
    ]
    _ratios(rows)
    assert {r["fastest_peer"] for r in rows} == {"numba-f32-fast"}
    assert rows[0]["ratio_to_fastest_peer"] == 10.0  # the OpenCL builds are no peer
