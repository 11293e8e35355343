"""The OpenCL kernel against the numpy reference: bit for bit (docs/physics.md §5)."""

import dataclasses
import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from stickles.benchmark.verify import random_genomes
from stickles.body import load_body
from stickles.engines.base import Job
from stickles.engines.reference import ReferenceEngine
from stickles.errors import StickleError
from stickles.resources import configs_dir, kernels_dir
from stickles.world import load_world

cl = pytest.importorskip("pyopencl")
from stickles.engines import layout, opencl  # noqa: E402

SHIPPED = ("stickle", "long-limbs", "short-limbs", "asym-leg", "long-legs")
SHIPPED_WORLDS = sorted(p.stem for p in (configs_dir() / "worlds").glob("*.toml"))
FRAMES = 120

# A body the code has never seen: another topology (a tail, no head, one arm),
# other lengths, limits and masses, an offset attachment on a child.
ODD_BODY = """
name = "odd"
[[bone]]
name = "trunk"
length = 0.5
mass = 20.0
direction = [0, 0, 1]
[[bone]]
name = "tail"
parent = "trunk"
attach = "start"
offset = [-0.1, 0, 0.05]
length = 0.7
mass = 4.0
direction = [-1, 0, -1]
  [[bone.dof]]
  name = "tail_swing"
  axis = "z"
  lo = -60
  neutral = 0
  hi = 60
  group = "head"
  [[bone.dof]]
  name = "tail_lift"
  axis = "y"
  lo = -30
  neutral = 10
  hi = 80
  group = "head"
[[bone]]
name = "arm"
parent = "trunk"
offset = [0, 0.25, 0]
length = 0.8
mass = 3.0
direction = [0, 0, -1]
  [[bone.dof]]
  name = "arm_flex"
  axis = "y"
  lo = -170
  neutral = -20
  hi = 40
  group = "left_arm"
[[bone]]
name = "hand"
parent = "arm"
offset = [0.05, 0, 0]
length = 0.2
mass = 0.5
direction = [1, 0, 0]
  [[bone.dof]]
  name = "wrist"
  axis = "x"
  lo = -90
  neutral = 0
  hi = 90
  group = "left_arm"
[[bone]]
name = "leg"
parent = "trunk"
attach = "start"
length = 0.9
mass = 9.0
direction = [0, -0.2, -1]
  [[bone.dof]]
  name = "hip"
  axis = "y"
  lo = -120
  neutral = 0
  hi = 30
  group = "right_leg"
  [[bone.dof]]
  name = "hip_out"
  axis = "x"
  lo = -40
  neutral = 0
  hi = 10
  group = "right_leg"
"""


@pytest.fixture(scope="module")
def odd_body(tmp_path_factory):
    path = tmp_path_factory.mktemp("bodies") / "odd.toml"
    path.write_text(ODD_BODY)
    return load_body(path)


def _job(body, world_name, ns, n=12, seed=0, frames=FRAMES):
    rng = np.random.default_rng(seed)
    world = load_world(world_name).with_frames(frames)
    return Job(random_genomes(rng, n, body, ns), body, world, record=tuple(range(n)))


def _assert_identical(ref, ker):
    np.testing.assert_array_equal(ker.fitness, ref.fitness)
    np.testing.assert_array_equal(ker.vertices, ref.vertices)
    np.testing.assert_array_equal(ker.contacts, ref.contacts)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", SHIPPED_WORLDS)
@pytest.mark.parametrize("body", SHIPPED)
def test_shipped_bodies_bit_identical(precision, world, body):
    job = _job(load_body(body), world, ns=3)
    ref = ReferenceEngine(precision).evaluate(job)
    ker = opencl.OpenCLEngine(precision).evaluate(job)
    assert ker.contacts.any() and (ref.fitness != 0).all()
    _assert_identical(ref, ker)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", SHIPPED_WORLDS)
def test_ns15_whole_trajectory_state_bit_identical(precision, world):
    """NS 15, each engine stepping its own state from frame 0 in chunks: the
    pelvis, torso rotation, vertices, contacts, joint angles and centre of
    mass start agree to the bit at every chunk's end, and so does fitness."""
    job = _job(load_body("stickle"), world, ns=15, n=8, frames=120)
    ref, ker = ReferenceEngine(precision), opencl.OpenCLEngine(precision)
    a, b = ref.initial_state(job), ker.initial_state(job)
    moved = False
    while a.frame < job.world.frames:
        a, b = ref.advance(job, a, 30), ker.advance(job, b, 30)
        assert a.frame == b.frame
        for q in ("p", "R", "w", "contact", "theta", "com0"):
            np.testing.assert_array_equal(getattr(b, q), getattr(a, q), err_msg=q)
        moved |= bool(a.contact.any()) and bool((a.theta != 0).any())
    assert moved
    _assert_identical(ref.evaluate(job), ker.evaluate(job))


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("world", ["rotating", "torso-locked"])
def test_unseen_body_bit_identical(precision, world, odd_body):
    job = _job(odd_body, world, ns=2, frames=200)
    ref = ReferenceEngine(precision).evaluate(job)
    for specialise in (True, False):
        ker = opencl.OpenCLEngine(precision, specialise=specialise).evaluate(job)
        _assert_identical(ref, ker)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_mixed_launch_equals_separate_runs(precision, odd_body):
    """Bodies, worlds and NS mixed in ONE launch give each job's own bits."""
    jobs = [
        _job(load_body("stickle"), "rotating", 2, n=5, seed=1),
        _job(odd_body, "torso-locked", 15, n=9, seed=2),
        _job(load_body("long-limbs"), "torso-locked", 3, n=3, seed=3, frames=80),
    ]
    eng = opencl.OpenCLEngine(precision)
    together = eng.evaluate_many(jobs)
    for job, got in zip(jobs, together, strict=True):
        _assert_identical(ReferenceEngine(precision).evaluate(job), got)


@pytest.mark.parametrize("vw", [1, 2, 16])
def test_vector_widths_agree(vw):
    job = _job(load_body("stickle"), "rotating", 3, n=7)
    ref = ReferenceEngine("float32").evaluate(job)
    _assert_identical(ref, opencl.OpenCLEngine("float32", vw=vw).evaluate(job))


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_one_step_from_a_loaded_state(precision):
    """Step-wise agreement: the same state in, one frame, every quantity equal."""
    job = _job(load_body("stickle"), "rotating", 3, n=10)
    job = Job(job.genomes, job.body, job.world)
    ref_eng = ReferenceEngine(precision)
    ker_eng = opencl.OpenCLEngine(precision)
    state = ref_eng.advance(job, ref_eng.initial_state(job), 37)
    a = ref_eng.advance(job, state, 1)
    b = ker_eng.advance(job, state, 1)
    assert b.frame == a.frame == 38
    for q in ("p", "R", "w", "contact", "com0", "theta"):
        np.testing.assert_array_equal(getattr(b, q), getattr(a, q), err_msg=q)
    # and the kernel's own initial state equals the reference's
    s0, r0 = ker_eng.initial_state(job), ref_eng.initial_state(job)
    np.testing.assert_array_equal(s0.w, r0.w)
    np.testing.assert_array_equal(s0.theta, r0.theta)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_one_step_carries_the_loaded_joint_angles(precision):
    """A loaded state's angles are where the limited joints start from: angles
    moved away from the controller's path give the reference's next frame."""
    body = load_body("stickle")
    world = dataclasses.replace(load_world("rotating"), max_joint_speed=3.0)
    job = Job(random_genomes(np.random.default_rng(8), 9, body, 3), body, world)
    ref_eng = ReferenceEngine(precision)
    state = ref_eng.advance(job, ref_eng.initial_state(job), 20)
    neutral = np.radians([d.neutral for d in body.dofs])
    state.theta = np.broadcast_to(neutral, state.theta.shape).astype(state.theta.dtype)
    a = ref_eng.advance(job, state, 1)
    b = opencl.OpenCLEngine(precision).advance(job, state, 1)
    for q in ("p", "R", "w", "contact", "theta"):
        np.testing.assert_array_equal(getattr(b, q), getattr(a, q), err_msg=q)
    assert not np.array_equal(
        a.theta,
        ref_eng.advance(
            job, ref_eng.advance(job, ref_eng.initial_state(job), 20), 1
        ).theta,
    )


def test_recorded_kernel_trajectories_keep_invariants():
    body = load_body("stickle")
    job = _job(body, "rotating", 3, n=8, frames=300)
    ev = opencl.OpenCLEngine("float64").evaluate(job)
    v = ev.vertices
    assert np.abs(v[..., 2].min(axis=2)).max() <= 1e-9
    for bone in body.bones:
        seg = np.linalg.norm(v[:, :, bone.end] - v[:, :, bone.start], axis=-1)
        np.testing.assert_allclose(seg, bone.length, rtol=1e-9)


def test_zero_genome_stands_still():
    body = load_body("stickle")
    g = np.zeros((3, body.n_dof, 3, 2))
    for world in ("rotating", "torso-locked"):
        job = Job(g, body, load_world(world).with_frames(60), record=(0,))
        ev = opencl.OpenCLEngine("float32").evaluate(job)
        assert (ev.fitness == 0).all()
        assert (ev.vertices[0] == ev.vertices[0, :1]).all()


def test_cold_cache_build_then_cached(tmp_path):
    """A build with an empty PoCL cache writes its binary; a second process
    loads it and compiles nothing (its binaries are left as they were). The
    time this saves is measured by bench/cache_bench.py, not here."""
    script = textwrap.dedent("""
        import numpy as np
        from stickles.body import load_body
        from stickles.world import load_world
        from stickles.engines.base import Job
        from stickles.engines.opencl import OpenCLEngine
        e = OpenCLEngine("float32")
        job = Job(np.zeros((2, 18, 2, 2)), load_body("stickle"),
                  load_world("rotating").with_frames(3))
        print(e.evaluate(job).fitness.tolist())
    """)
    cache = tmp_path / "pocl"
    env = dict(os.environ, POCL_CACHE_DIR=str(cache))
    if "PoCL" not in opencl.select_device(None).platform.version:
        pytest.skip("the default device is not PoCL")

    def run():
        out = subprocess.run(
            [sys.executable, "-c", script],
            env=env,
            check=True,
            capture_output=True,
            text=True,
        )
        return out.stdout.strip().splitlines()[-1]

    def files():  # the program and kernel binaries (not PoCL's access stamps)
        return {
            p: (p.stat().st_size, p.stat().st_mtime_ns)
            for p in cache.rglob("*")
            if p.suffix in (".bc", ".so")
        }

    assert run() == "[0.0, 0.0]"
    built = files()
    assert any(p.suffix == ".so" for p in built), "PoCL cached no binary"
    assert run() == "[0.0, 0.0]"
    assert files() == built  # nothing compiled or rewritten


def test_build_failure_names_log_and_options(tmp_path, monkeypatch):
    (tmp_path / opencl.KERNEL_FILE).write_text("__kernel void stickleworld( {")
    monkeypatch.setattr(opencl, "kernels_dir", lambda: tmp_path)
    eng = opencl.OpenCLEngine("float32", vw=2)
    job = _job(load_body("stickle"), "rotating", 2, n=2, frames=2)
    with pytest.raises(StickleError) as e:
        eng.evaluate(job)
    msg = str(e.value)
    assert "failed" in msg and "-DVW=2" in msg and "error" in msg.lower()


def test_the_kernel_takes_its_chunk_layout_from_the_host():
    """The kernel defines none of the layout of its chunks, bodies and worlds
    itself, and every CH_, B_, BR_, D_ and W_ name it reads is one of the
    host's -D options: a field added, removed or moved on one side alone fails
    here or in the build."""
    source = (kernels_dir() / opencl.KERNEL_FILE).read_text()
    passed = {o[2:].partition("=")[0] for o in layout.layout_defines()}
    name = r"((?:CH|B|BR|D|W)_[A-Z0-9_]+)"
    used = set(re.findall(rf"\b{name}\b", source))
    defined = set(re.findall(rf"#define\s+{name}", source))
    assert used == passed and not defined
    options = opencl.build_options("float32", 4, 20, 16, 24)
    assert set(layout.layout_defines()) <= set(options)
    want = {"CH_INTS": 9, "B_INTS": 7, "B_REALS": 7, "D_REALS": 6, "W_REALS": 5}
    assert all(f"-D{k}={v}" in options for k, v in want.items())


def test_unknown_device_lists_devices():
    with pytest.raises(StickleError, match="no OpenCL device matches 'no-such-gpu'"):
        opencl.OpenCLEngine("float32", device="no-such-gpu")


def test_no_platform_is_one_clear_message(monkeypatch):
    def none():
        raise cl.LogicError("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")

    monkeypatch.setattr(cl, "get_platforms", none)
    with pytest.raises(StickleError, match="no OpenCL platform found.*--engine numpy"):
        opencl.select_device(None)


def test_float64_refused_without_fp64(monkeypatch):
    real = opencl.select_device(None)

    class NoFp64:
        name = real.name
        extensions = real.extensions.replace("cl_khr_fp64", "")

    monkeypatch.setattr(opencl, "select_device", lambda spec: NoFp64())
    with pytest.raises(StickleError, match="has no float64.*--engine numpy"):
        opencl.OpenCLEngine("float64")


class FakePlatform:
    def __init__(self, name: str):
        self.name = name


class FakeDevice:
    """What select_device and launch_config read of a device."""

    def __init__(self, name, platform, kind=None, extensions="", **attrs):
        self.name, self.platform = name, FakePlatform(platform)
        self.type = kind if kind is not None else cl.device_type.CPU
        self.extensions = extensions
        self.native_vector_width_float = self.native_vector_width_double = 4
        self.max_work_group_size = 1024
        self.__dict__.update(attrs)


@pytest.mark.parametrize("spec", ["pocl", "PoCL", "intel", "nvidia"])
def test_a_platform_name_picks_that_platforms_first_device(spec, monkeypatch):
    found = [
        ("0:0", FakeDevice("Intel(R) Xeon(R)", "Portable Computing Language")),
        ("1:0", FakeDevice("Intel(R) Xeon(R)", "Intel(R) OpenCL")),
        ("2:0", FakeDevice("H100", "NVIDIA CUDA", cl.device_type.GPU)),
        ("2:1", FakeDevice("A100", "NVIDIA CUDA", cl.device_type.GPU)),
    ]
    monkeypatch.setattr(opencl, "_devices", lambda: found)
    want = {"pocl": "0:0", "intel": "1:0", "nvidia": "2:0"}[spec.lower()]
    # "intel" is Intel's platform, not PoCL's device on an Intel CPU
    assert opencl.select_device(spec) is dict(found)[want]


def test_a_platform_that_is_not_here_says_what_is_and_how_to_get_it(monkeypatch):
    monkeypatch.setattr(opencl, "_devices", lambda: [("0:0", FakeDevice("cpu", "X"))])
    monkeypatch.setattr(opencl, "list_platforms", lambda: ["X (OpenCL 3.0)"])
    with pytest.raises(StickleError) as info:
        opencl.select_device("oclgrind")
    assert str(info.value) == (
        "no oclgrind OpenCL platform here (platforms: X (OpenCL 3.0)); "
        "to get it: pip install 'stickles[oclgrind]'"
    )


def test_the_platform_names_work_on_the_real_platforms():
    platform = opencl.select_device("pocl").platform.name
    assert platform == "Portable Computing Language"
    assert opencl.select_device("POCL").platform.name == platform


@pytest.mark.parametrize(
    "extensions, attrs, limit, want",
    [
        ("cl_nv_device_attribute_query", {"warp_size_nv": 32}, 1024, (1, 64)),
        ("cl_amd_device_attribute_query", {"wavefront_width_amd": 64}, 256, (1, 128)),
        ("", {}, 1024, (1, 64)),  # no extension to ask: 32 assumed, never asked
        ("", {}, 32, (1, 32)),
    ],
)
def test_a_gpu_launch_is_vw_1_and_a_multiple_of_its_warp(
    extensions, attrs, limit, want
):
    gpu = FakeDevice(
        "gpu", "P", cl.device_type.GPU, extensions, max_work_group_size=limit, **attrs
    )
    vw, size, why = opencl.launch_config(gpu, "float32")
    assert (vw, size) == want and why.startswith("GPU: VW 1")


def test_a_cpu_launch_is_its_native_width_and_one_chunk_a_group():
    cpu = FakeDevice("cpu", "P", native_vector_width_float=8)
    assert opencl.launch_config(cpu, "float32")[:2] == (8, 1)
    assert opencl.launch_config(cpu, "float64")[:2] == (4, 1)


def test_the_launch_is_in_the_provenance_and_a_forced_width_says_so():
    auto = opencl.OpenCLEngine("float32").provenance()
    vw, size, why = opencl.launch_config(opencl.select_device(None), "float32")
    assert (auto["vw"], auto["local_size"], auto["launch"]) == (vw, size, why)
    forced = opencl.OpenCLEngine("float32", vw=2).provenance()
    assert forced["vw"] == 2 and forced["launch"] == f"{why}; VW given"


class Counted:
    """A device that counts the reads of its NVIDIA compute capability."""

    def __init__(self, extensions: str):
        self.extensions = extensions
        self.asked = 0
        self.compute_capability_minor_nv = 0

    @property
    def compute_capability_major_nv(self):
        self.asked += 1
        return 9


def test_pyopencl_asks_only_an_nvidia_device_whether_it_is_one():
    import pyopencl.characterize as characterize

    opencl._cl()
    other, nvidia = Counted("cl_khr_fp64"), Counted("cl_nv_device_attribute_query")
    assert characterize.nv_compute_capability(other) is None
    assert characterize.nv_compute_capability(nvidia) == (9, 0)
    assert (other.asked, nvidia.asked) == (0, 1)
