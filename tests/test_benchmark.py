"""The benchmark module on tiny settings: report shape, flop model, peak."""

import json
import time

import numpy as np
import pytest
from helpers import one_error, run_cli

from stickles import benchmark
from stickles.body import load_body
from stickles.engines import ENGINES
from stickles.errors import StickleError

pytest.importorskip("pyopencl")


def test_tiny_bench_report_json_and_plot(tmp_path):
    report = benchmark.run_bench(
        batches=(8, 16),
        frames=6,
        engines=("opencl-f32", "numpy"),
        repeat=2,
        json_path=tmp_path / "bench.json",
        plot_path=tmp_path / "bench.png",
    )
    assert json.loads((tmp_path / "bench.json").read_text())["settings"]["frames"] == 6
    assert (tmp_path / "bench.png").stat().st_size > 0
    rows = {(r["engine"], r["batch"]): r for r in report["results"]}
    assert set(rows) == {(e, b) for e in ("opencl-f32", "numpy") for b in (8, 16)}
    cl = rows["opencl-f32", 8]
    assert cl["frames_timed"] == 6 and cl["kernel_msfps"]["median"] > 0
    assert rows["numpy", 16]["ratio_to_numpy"] == 1.0
    assert report["machine"]["opencl"]["opencl-f32"]["vw"] >= 1
    limit = report["limit"]["engines"]["opencl-f32"]
    assert limit["flops"]["total"] > 0 and len(limit["by_batch"]) == 2
    assert benchmark.limit_lines(report) and benchmark.bench_table(report).row_count


def test_bench_steps_count_rounds_from_one_and_reach_the_total():
    seen = []
    report = benchmark.run_bench(
        batches=(8,),
        frames=4,
        engines=("numpy",),
        repeat=2,
        progress=lambda msg, done, total: seen.append((msg, done, total)),
    )
    total = benchmark.runner.steps_of((8,), ("numpy",), 2)
    assert [d for _, d, _ in seen] == list(range(total))
    assert {t for _, _, t in seen} == {total}
    assert [m for m, _, _ in seen[1:4]] == [
        "first run: numpy batch 8",
        "round 1/2: numpy batch 8",
        "round 2/2: numpy batch 8",
    ]
    (row,) = report["results"]
    assert row["load_before_max"] >= 0


def test_a_loaded_machine_is_named_and_its_figures_marked():
    report = {
        "machine": {"cores": 2},
        "results": [
            {
                "engine": e,
                "batch": 32,
                "frames_timed": 900,
                "load_before_max": load,
                "msfps": {"median": 5.0, "min": 4.0, "max": 6.0},
                "cpu_msfps": {"median": 2.5},
            }
            for e, load in (("opencl-f32", 2.4), ("opencl-f64", 0.3))
        ],
    }
    warning = benchmark.output.load_warning(report)
    assert warning.startswith(
        "warning: the load average before a timed run "
        "exceeded half the 2 cores (up to 2.4) for 1 of 2"
    )
    table = benchmark.bench_table(report, 80)
    assert list(table.columns[3].cells) == ["5*", "5"]
    report["results"][0]["load_before_max"] = 1.0
    assert benchmark.output.load_warning(report) is None


def test_slow_engines_time_fewer_frames():
    assert benchmark.frames_timed("numpy", 16384, 900) == benchmark.MIN_FRAMES
    assert benchmark.frames_timed("numpy", 32, 900) == 900
    assert benchmark.frames_timed("opencl", 16384, 900) == 900


def test_engine_names():
    assert benchmark.parse_engine("opencl") == ("opencl", "float32")
    assert benchmark.parse_engine("numba-f32") == ("numba", "float32")
    assert benchmark.parse_engine("numpy") == ("numpy", "float64")
    with pytest.raises(StickleError, match="unknown bench engine"):
        benchmark.parse_engine("cuda-f16")


def test_the_bench_names_every_engine_of_the_registry():
    """Each engine of stickles.engines.ENGINES is benched by name in both
    precisions, its plain name in its own default; a full-speed name only
    where the engine has that build; and the help and errors name them."""
    from stickles.benchmark.engines import names_text

    for kind, entry in ENGINES.items():
        names = [n for n in benchmark.EVERY_ENGINE if n.split("-")[0] == kind]
        exact = [n for n in names if not n.endswith("-fast")]
        assert {benchmark.parse_engine(n) for n in exact} == {
            (kind, "float32"),
            (kind, "float64"),
        }
        assert benchmark.parse_engine(kind) == (kind, entry.precision)
        assert bool(set(names) - set(exact)) is entry.fast
        assert all(n in names_text() for n in exact)


TINY_BODY = """name = "tiny"
[[bone]]
name = "torso"
length = 0.6
mass = 35.0
direction = [0, 0, 1]
[[bone]]
name = "leg"
parent = "torso"
length = 0.5
mass = 5.0
offset = [0, 0.1, 0]
direction = [0, 0, -1]
[[bone.dof]]
name = "hip"
axis = "y"
lo = -30
neutral = 0
hi = 30
group = "left_leg"
"""


def test_flop_model_is_a_hand_count_of_the_kernel_for_a_tiny_body(tmp_path):
    """Two bones (the leg on an offset), one DOF, 4 vertices, NS 2: each
    section's + - * / sqrt counted by hand from kernels/stickleworld.cl and
    stickle_sincos.h, one frame of one chunk."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_BODY)
    body = load_body(path)
    assert (body.n_dof, body.n_vertices) == (1, 4)
    straight = {
        # F = F + A S, F = F + B C per sine (2 x 2); tgt = (D0 + Fp D1) - Fn D2
        # (4); d = tgt - th (1); th + lv and th - lv (2)
        "controller": 2 * 4 + 4 + 1 + 2,
        "joint rotations": 3 * (2 + 1 + 2 + 1),  # c_i1, c_i2 for k = 0..2
        # rx/ry/rz of the offset vertex and of both bones' ends: 3 mul, 3 add
        "bone points": 3 * 3 * 6,
        # per vertex cnt + mask, sx + (wx - (p0 + rx)), the same in y; then
        # sx / safe, sy / safe and their two sums into p
        "friction": 4 * (1 + 3 + 3) + 4,
        "contacts": 4,  # pz + rz per vertex
        "remember": 4 * 3,  # w = p + r
    }
    # quadrant n (3), r = (x - n hi) - n lo (4), z = r r (1), s = r + (r z) ps
    # (3), c = (1 - h z) + (z z) pc (5), then 2 per Horner step of ps and pc
    sincos = {"float32": 3 + 4 + 1 + 3 + 5 + 2 * (3 + 3), "float64": 28 + 2 * 6}
    for precision, sc in sincos.items():
        f = benchmark.flop_model(body, 2, precision, rotation=False)
        want = straight | {"joint sincos": sc}
        assert f == want | {"total": sum(want.values())}
    pairs, slots, falls, steps, top = 3.0, 2.5, 0.5, 4.0, 2.0
    g = benchmark.flop_model(body, 2, "float32", True, pairs, slots, falls, steps, top)
    topple = {
        # G += m (rs + re) per bone and axis (3 x 3 x 2); ux, uy per vertex
        "centre of mass": 2 * 9 + 4 * 2,
        # per filled slot cnt + mask; per compaction step kv + 1
        "contact compaction": slots + steps,
        # per pair bv + 1, ex, ey (3), ee (3), t's numerator (3) and division
        # (1), qx, qy (4), d2 (3); per outer trip av + 1
        "hull scan": pairs * 17 + top,
        # delta = sqrt(Qx Qx + Qy Qy) (4), hx, hy (2); per trip the dot
        # (sx - Qx) hx + (sy - Qy) hy (5) and kv + 1
        "balance test": 6 + top * 6,
        # H (1), L (4), phi (5), H / Ls (1), sincos (28), 1 - c (1), M01 (2),
        # the other M entries (10), R (3 x 3 x 5), the pivot px, py (2), M v
        # (2 x 5), p += px + M v (4), r (4 vertices x 3 x 5)
        "fall": falls * (1 + 4 + 5 + 1 + 28 + 1 + 2 + 10 + 45 + 2 + 10 + 4 + 60),
        "contacts again": 4,
    }
    for section, flops in topple.items():
        assert g[section] == flops, section


def test_nominal_peak_from_given_factors():
    p = benchmark.nominal_peak(cores=2, simd_lanes=8, fma_units=1, ghz=2.0)
    assert p["gflops_fp32"] == 64.0 and p["gflops_fp64"] == 32.0
    assert p["factors"]["cores"]["source"] == "given"


def test_flat_body_lies_on_the_ground():
    flat = benchmark.flat_body()
    from stickles.engines.base import Job
    from stickles.engines.reference import ReferenceEngine
    from stickles.world import load_world

    job = Job(np.zeros((1, flat.n_dof, 2, 2)), flat, load_world("rotating"))
    state = ReferenceEngine("float64").initial_state(job)
    assert state.contact.all() and np.abs(state.w[..., 2]).max() < 1e-12


def test_ratios_to_numpy_and_the_fastest_peer():
    from stickles.benchmark.runner import _ratios

    def row(engine, batch, msfps):
        return {"engine": engine, "batch": batch, "msfps": {"median": msfps}}

    rows = [
        row("opencl-f32", 32, 20.0),
        row("numpy", 32, 0.1),
        row("numba", 32, 1.0),
        row("numba-vec", 32, 2.0),
        row("jax-f32", 32, 4.0),
        row("opencl-f32", 64, 30.0),
        row("numba", 64, 3.0),
    ]
    _ratios(rows)
    cl, vec, cl64 = rows[0], rows[3], rows[5]
    assert cl["ratio_to_numpy"] == 200.0 and cl["ratio_to_fastest_peer"] == 5.0
    assert cl["fastest_peer"] == "jax-f32" and vec["ratio_to_fastest_peer"] == 0.5
    assert cl64["fastest_peer"] == "numba" and cl64["ratio_to_fastest_peer"] == 10.0
    assert "ratio_to_numpy" not in rows[5]


def test_sweep_bench_splits_each_run_of_a_sweep_into_kernel_and_host(tmp_path):
    from stickles.sweep.spec import load_sweep

    report = benchmark.run_sweep_bench(("smoke",), 2, tmp_path / "sweep.json")
    assert json.loads((tmp_path / "sweep.json").read_text())["settings"] == {
        "sweeps": ["smoke"],
        "repeat": 2,
    }
    [r] = report["results"]
    assert (r["sweep"], r["runs"], r["generations"], len(r["samples"])) == (
        "smoke",
        8,
        3,
        2,
    )
    # 8 runs: 12 stickles, then 2 * 3**2 children twice, 30 frames each
    assert r["stickle_frames"] == 8 * (12 + 2 * 18) * 30
    for s in (*r["samples"], r["first"]):  # the parts' sums: the fake clock's test
        assert s["kernel"] > 0 and set(benchmark.sweeps.PARTS) <= set(s)
    wall = r["wall_seconds"]["median"]
    assert r["runs_per_hour"] == pytest.approx(3600 * 8 / wall)
    share = np.median([1 - s["kernel"] / s["wall"] for s in r["samples"]])
    assert r["host_share"]["median"] == pytest.approx(share)
    assert benchmark.sweep_table(report).row_count == 1
    assert len(load_sweep("smoke").runs) == 8


def test_sweep_stickle_frames_follow_a_strategys_budget(tmp_path):
    """A CMA-ES run with a budget of 100 evaluations makes 3 generations of 32
    stickles (96 evaluations), whatever `generations` says."""
    from stickles.sweep.spec import load_sweep

    path = tmp_path / "budget.toml"
    path.write_text(
        'base = "paper"\nframes = 30\n[axes]\nstrategy = ["cma-es"]\n'
        "evaluations = [100]\n"
    )
    sweep = load_sweep(path)
    assert benchmark.sweeps.sweep_stickle_frames(sweep) == 96 * 30


def test_sweep_bench_refuses_no_sweep():
    with pytest.raises(StickleError, match="needs a sweep name"):
        benchmark.run_sweep_bench((), 1)


class _Clock:
    """A clock that moves only when told: every timed part's seconds known."""

    def __init__(self):
        self.now = 0.0
        self.spent = dict.fromkeys(("kernel", *benchmark.sweeps.PARTS), 0.0)

    def __call__(self) -> float:
        return self.now

    def spend(self, part: str, seconds: float) -> None:
        self.now += seconds
        self.spent[part] += seconds


class _TimedStub:
    """The real engine's fitness, its kernel, build and launch seconds spent
    on the fake clock (a build on the first call only)."""

    def __init__(self, engine, clock: _Clock):
        self._engine, self._clock = engine, clock
        self.last_kernel_seconds = self.last_build_seconds = 0.0

    def __getattr__(self, name):
        return getattr(self._engine, name)

    def evaluate_packed(self, packed, jobs):
        out = self._engine.evaluate_packed(packed, jobs)
        first = self._clock.spent["build"] == 0
        self.last_kernel_seconds, self.last_build_seconds = 1.0, 64.0 * first
        self._clock.spend("kernel", 1.0)
        self._clock.spend("build", 64.0 * first)
        self._clock.spend("launch", 2.0)
        return out


def test_sweep_bench_parts_add_up_on_a_fake_clock(monkeypatch, tmp_path):
    """Each kind of work spends known seconds on a clock that moves only then:
    every part reads back its own seconds exactly, so a part timed inside
    another (counted twice) or left out shows (no part counted twice)."""
    from stickles.strategies.ga import PaperGA
    from stickles.sweep import driver, lockstep, packing

    clock = _Clock()
    monkeypatch.setattr(time, "perf_counter", clock)

    def spending(part, seconds, f):
        def wrapped(*args, **kwargs):
            out = f(*args, **kwargs)
            clock.spend(part, seconds)
            return out

        return wrapped

    real = lockstep.get_engine

    def stub(*args, **kwargs):
        return _TimedStub(real(*args, **kwargs), clock)

    monkeypatch.setattr(lockstep, "get_engine", stub)
    for owner, name, part, seconds in (
        (packing, "write_genes", "genes", 4.0),
        (PaperGA, "tell_many", "ga", 8.0),
        (driver, "write_slice", "store", 16.0),
        (driver, "register", "other", 32.0),
    ):
        monkeypatch.setattr(owner, name, spending(part, seconds, getattr(owner, name)))
    sample = benchmark.sweeps.time_sweep("smoke", tmp_path)
    assert clock.spent["kernel"] > 0 and clock.spent["ga"] > 0  # the stubs ran
    assert {p: sample[p] for p in clock.spent} == clock.spent
    assert sample["wall"] == clock.now


def test_host_overhead_times_the_paper_gas_own_step_on_a_fake_clock(monkeypatch):
    """The generation's breeding is `PaperGA.tell_many` of every run at once
    (the GA's defaults: 32 children a run), its seconds the GA's; a numpy
    evaluation counts whole as the kernel's."""
    from stickles.strategies.ga import PaperGA
    from stickles.world import load_world

    clock = _Clock()
    monkeypatch.setattr(time, "perf_counter", clock)
    body, world = load_body("stickle"), load_world("rotating").with_frames(3)
    bencher = benchmark.engines.make_bencher("numpy", body, world, 2)
    real_evaluate, real_tell = bencher.engine.evaluate, PaperGA.tell_many
    told = []

    def evaluate(job):
        clock.spend("kernel", 1.0)
        return real_evaluate(job)

    def tell_many(self, populations, fitness, rngs):
        told.append((populations.shape, fitness.shape, len(rngs)))
        clock.spend("ga", 8.0)
        return real_tell(self, populations, fitness, rngs)

    monkeypatch.setattr(bencher.engine, "evaluate", evaluate)
    monkeypatch.setattr(PaperGA, "tell_many", tell_many)
    out = benchmark.host_overhead(bencher, body, world, 2, 64, 3, lambda m: None)
    assert told == [((2, 32, body.n_dof, 2, 2), (2, 32), 2)] * 4
    assert (out["batch"], out["runs"], out["generations"]) == (64, 2, 3)
    assert (out["wall_seconds"], out["kernel_seconds"], out["ga_seconds"]) == (
        9.0,
        1.0,
        8.0,
    )
    assert out["engine_host_seconds"] == 0.0 and out["outside_kernel"] == 8.0 / 9.0


def test_each_opencl_engine_runs_on_each_device_and_the_others_once(monkeypatch):
    from stickles.engines import opencl

    names = ["opencl-f32", "opencl-f64-fast", "numpy", "numba-f32"]
    on = benchmark.engines.on_devices
    assert on(names, []) == names
    assert on(names, ["pocl", " intel"]) == [
        "opencl-f32@pocl",
        "opencl-f32@intel",
        "opencl-f64-fast@pocl",
        "opencl-f64-fast@intel",
        "numpy",
        "numba-f32",
    ]
    # all: the platforms present but the simulators, then any named besides
    monkeypatch.setattr(opencl, "platform_names", lambda simulators: ["intel", "pocl"])
    assert on(["opencl-f32", "numpy"], ["all", "1"]) == [
        "opencl-f32@intel",
        "opencl-f32@pocl",
        "opencl-f32@1",
        "numpy",
    ]


def test_the_platforms_present_by_their_device_names():
    from stickles.engines import opencl

    every = opencl.platform_names()
    assert "pocl" in every
    assert opencl.platform_names(simulators=False) == [
        p for p in every if p not in opencl.SIMULATORS
    ]
    for name in every:
        assert opencl.select_device(name) is not None


def test_a_bench_on_two_devices_is_one_report_with_each_device(tmp_path):
    report = benchmark.run_bench(
        batches=(8,),
        frames=4,
        engines=("opencl-f32", "numpy"),
        repeat=1,
        devices=("pocl", "Portable"),  # a platform's name, a name substring
    )
    names = [r["engine"] for r in report["results"]]
    assert names == ["opencl-f32@pocl", "opencl-f32@Portable", "numpy"]
    assert report["settings"]["devices"] == ["pocl", "Portable"]
    seen = report["machine"]["opencl"]
    assert seen["opencl-f32@pocl"]["platform"] == "Portable Computing Language"
    assert seen["opencl-f32@Portable"] == seen["opencl-f32@pocl"]
    assert seen["opencl-f32@pocl"]["launch"].startswith("native float32")
    # the same device twice is named once
    shown = benchmark.output.devices_text(report["machine"])
    assert shown.count(seen["opencl-f32@pocl"]["device"]) == 1
    assert list(report["limit"]["engines"]) == names[:2]


def test_only_an_opencl_engine_takes_a_device():
    from stickles.world import load_world

    body, world = load_body("stickle"), load_world("rotating")
    with pytest.raises(StickleError, match="only an opencl engine runs on a device"):
        benchmark.engines.make_bencher("numpy@pocl", body, world, 2)


def test_devices_are_refused_beside_a_sweep_or_scaling_bench(capsys):
    for other in (["--sweep", "smoke"], ["--scaling", "s.json"]):
        code, _, err = run_cli(capsys, "bench", "--devices", "pocl", *other)
        one_error(code, err, "--devices is for the throughput bench, not --sweep")
